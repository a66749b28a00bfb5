"""Matching a framework's mesh entities to the Problem's, by node indices.

Frameworks number facets (and sometimes nodes) their own way; the Problem names facets
by their node indices. Sorting each facet's nodes gives a key independent of orientation.
"""

from __future__ import annotations

import numpy as np

from femcheck.contracts.geometry import facet_keys


def locate_facets(candidates: np.ndarray, wanted: np.ndarray, n_nodes: int, group: str,
                  require_all: bool = True) -> np.ndarray:
    """Indices into ``candidates`` (framework facets as node rows) of the ``wanted`` facets.

    With ``require_all`` a wanted facet missing from the candidates is an error naming the
    group and the facet (it means the group's facets are not facets of this mesh). Under
    MPI a rank holds only some facets, so callers pass ``require_all=False`` there.
    """
    candidate_keys = facet_keys(_as_rows(candidates), n_nodes)
    wanted_keys = facet_keys(_as_rows(wanted), n_nodes)
    if len(candidate_keys) == 0:  # e.g. an MPI rank that holds no cells
        n_wanted = len(wanted_keys)
        found, position, order = np.zeros(n_wanted, bool), np.zeros(n_wanted, int), np.zeros(1, int)
    else:
        order = np.argsort(candidate_keys)
        position = np.minimum(np.searchsorted(candidate_keys, wanted_keys, sorter=order),
                              len(order) - 1)
        found = candidate_keys[order[position]] == wanted_keys
    if require_all and not found.all():
        missing = np.asarray(wanted)[np.flatnonzero(~found)[0]]
        raise ValueError(f"boundary group {group!r}: facet with nodes {missing.tolist()} is not "
                         "a mesh facet")
    return np.sort(order[position[found]])


def _as_rows(facets: np.ndarray) -> np.ndarray:
    """Facets as node rows; a 1D mesh's facets may come as a flat array of single nodes.

    Not ``reshape(len, -1)``: an MPI rank without cells holds a (0, k) array, whose
    width -1 cannot be inferred.
    """
    facets = np.asarray(facets)
    return facets if facets.ndim == 2 else facets.reshape(-1, 1)
