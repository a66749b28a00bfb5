"""The result cache: a stored result is served only while everything that made it is unchanged.

A Solution is a deterministic function of what the solver receives and of the code and
libraries that solve it. Each of these is either in the key or verified on lookup:

- the key (``solve_key``) hashes the *built* Problem's content (``problem_digest``: every
  array by dtype, shape and bytes; material, conditions, loads, probes, compute, params),
  not its spec or a file path, so an edited case file or a replaced mesh file is a new
  key; plus the adapter name, its options, the number of ranks, the Python version and the
  versions of the distributions the adapter declares (``Adapter.framework_versions``);
- code: the isolated child lists the sha256 of every source file it imported from outside
  the Python installation and site-/dist-packages (``imported_sources``: the project's
  packages, a user's adapter or case module). The entry keeps that manifest and a lookup
  re-hashes the files: any difference is a miss. Third-party code is covered by its
  version in the key;
- an entry is verified on load: it must name the requested key and Problem digest, and its
  displacement must have the Problem's shape and the digest stored with it.

Derived values (error norms) are stored under their own key (``norms_key``: the solution
key, the displacement, the exact solution sampled on the mesh and the source of the norm
code) with a digest of the record; a mismatch recomputes them. Writes are atomic per
process (``atomic_write``). A cache that cannot be written is a warning, never a failure.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import json
import platform
import sys
from dataclasses import fields, is_dataclass, replace
from pathlib import Path

import numpy as np

from femcheck.contracts.problem import ExactSolution, Problem
from femcheck.contracts.solution import Solution, atomic_write, load_solution, save_solution
from femcheck.contracts.sources import file_sha256

PROJECT_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_CACHE_DIR = PROJECT_ROOT / ".cache" / "results"

# The code the error norms are computed by (reference.errors and what it uses).
_NORM_SOURCES = ("reference", "contracts", "femcheck/norms_by_difference.py")


# ---------------------------------------------------------------- content hashing


def _feed(digest, value) -> None:
    """Add ``value`` to ``digest`` unambiguously (type tags, lengths and field names)."""
    if isinstance(value, np.ndarray):
        array = np.ascontiguousarray(value)
        digest.update(f"ndarray{array.dtype.str}{array.shape}".encode())
        digest.update(array.view(np.uint8).reshape(-1) if array.size else b"")
    elif isinstance(value, ExactSolution):
        digest.update(b"exact")  # the harness's, never a solver's input: see norms_key
    elif is_dataclass(value) and not isinstance(value, type):
        digest.update(f"{type(value).__name__}{{".encode())
        for item in fields(value):
            later = item.metadata.get("hashed_unless_default")
            if later and getattr(value, item.name) == item.default:
                continue  # a field added later, at its default: older keys stay valid
            digest.update(item.name.encode() + b"=")
            _feed(digest, getattr(value, item.name))
        digest.update(b"}")
    elif isinstance(value, dict):
        digest.update(f"dict{len(value)}{{".encode())
        for key in sorted(value, key=str):
            _feed(digest, str(key))
            _feed(digest, value[key])
        digest.update(b"}")
    elif isinstance(value, (list, tuple)):
        digest.update(f"{type(value).__name__}{len(value)}(".encode())
        for item in value:
            _feed(digest, item)
        digest.update(b")")
    elif isinstance(value, (float, np.floating)):
        digest.update(f"float:{float(value).hex()};".encode())  # hex: exact, and -0.0 ≠ 0.0
    elif value is None or isinstance(value, (bool, int, str, np.bool_, np.integer, np.str_, Path)):
        text = str(value)
        digest.update(f"{type(value).__name__}{len(text)}:{text};".encode())
    else:
        # an unknown kind of value must not be silently left out of a cache key
        raise TypeError(f"cannot hash a {type(value).__name__} into a cache key: {value!r:.80}")


def content_digest(*values) -> str:
    """sha256 of plain data: arrays, numbers, strings, dicts, sequences, dataclasses."""
    digest = hashlib.sha256()
    for value in values:
        _feed(digest, value)
    return digest.hexdigest()


_last_problem: tuple[Problem | None, str] = (None, "")


def problem_digest(problem: Problem) -> str:
    """The content digest of a built Problem (remembered for the last Problem hashed).

    Every adapter of one case level asks for the same Problem object; the harness never
    changes a Problem's arrays after building it, so the identity memo is safe. Hashing
    a 2D Problem of 1e6 dofs (48 MB of arrays) takes about 0.04 s.
    """
    global _last_problem
    remembered, digest = _last_problem  # one read: runs solved side by side share the memo
    if remembered is not problem:
        digest = content_digest(problem)
        _last_problem = (problem, digest)
    return digest


def solve_key(adapter: str, problem: Problem, options: dict, n_ranks: int,
              versions: dict[str, str]) -> str:
    """The cache key of one solve: what the solver receives, how, and which libraries."""
    return content_digest({
        "adapter": adapter, "problem": problem_digest(problem), "options": options,
        "ranks": n_ranks, "python": platform.python_version(), "versions": versions,
    })[:32]


# ---------------------------------------------------------------- code manifests


def changed_source(manifest: dict[str, str]) -> str | None:
    """The first file of ``manifest`` whose content differs now, or None if none does.

    Files are re-hashed on every lookup rather than trusted by modification time: a
    rewrite within the file system's timestamp resolution must still be seen.
    """
    for path, expected in manifest.items():
        if file_sha256(path) != expected:
            return path
    return None


def source_files_digest(entries: tuple[str, ...], root: Path = PROJECT_ROOT) -> str:
    """sha256 over the .py files of project folders and files (relative names included)."""
    digest = hashlib.sha256()
    for entry in entries:
        path = root / entry
        for file in sorted(path.rglob("*.py")) if path.is_dir() else [path]:
            digest.update(str(file.relative_to(root)).encode() + b"\0" + file.read_bytes())
    return digest.hexdigest()


# ---------------------------------------------------------------- derived values


def _defining_file(function) -> str | None:
    """The source file of a function (through functools.partial), or None if it has none."""
    while isinstance(function, functools.partial):
        function = function.func
    try:
        return inspect.getsourcefile(function)
    except TypeError:  # a builtin or a callable object without Python source
        return None


def _exact_samples(problem: Problem) -> list:
    """The exact field and gradient at the nodes and cell centroids, and their source files.

    Together with the source of the functions that define the exact solution this pins
    the exact solution the norms are measured against.
    """
    exact = problem.exact
    centroids = problem.mesh.points[problem.mesh.cells].mean(axis=1)
    samples: list = [np.asarray(f(x), dtype=float) for f in (exact.displacement, exact.gradient)
                     for x in (problem.mesh.points, centroids)]
    files = [_defining_file(f) for f in (exact.displacement, exact.gradient)]
    return samples + [file_sha256(file) if file else "no source" for file in files]


def norms_key(solution_key: str, problem: Problem, displacement: np.ndarray,
              oracle_displacement: np.ndarray | None = None) -> str:
    """The key of the error norms of ``displacement`` against the Problem's exact solution
    (and the oracle's displacement, from whose error a framework's norms may be derived)."""
    oracle = (np.zeros(0) if oracle_displacement is None
              else np.asarray(oracle_displacement, dtype=float))
    return content_digest({
        "solution": solution_key, "problem": problem_digest(problem),
        "displacement": np.asarray(displacement, dtype=float), "oracle": oracle,
        "exact": _exact_samples(problem), "code": source_files_digest(_NORM_SOURCES),
    })[:32]


def _record_digest(key: str, values: dict) -> str:
    record = json.dumps({"key": key, "values": values}, sort_keys=True)
    return hashlib.sha256(record.encode()).hexdigest()


# ---------------------------------------------------------------- the cache


class ResultCache:
    """Solutions (and derived values, and report plots) on disk, verified on every read.

    Only successful results with a displacement of the Problem's shape are kept. Any
    OSError while writing is one warning on stderr naming the folder; the result is still used.
    """

    def __init__(self, directory: Path = DEFAULT_CACHE_DIR, enabled: bool = True):
        self.directory = Path(directory)
        self.enabled = enabled
        self._warned = False

    @property
    def plot_directory(self) -> Path:
        """Where report plots are kept: a ``plots`` folder inside the cache folder."""
        return self.directory / "plots"

    def _path(self, key: str) -> Path:
        return self.directory / f"{key}.npz"

    def _warn_unwritable(self, error: OSError) -> None:
        """Say once on stderr that nothing is cached: the run goes on, its results are kept."""
        if not self._warned:
            self._warned = True
            sys.stderr.write(f"femcheck: warning: the result cache {self.directory} cannot be "
                             f"written ({type(error).__name__}: {error}); results are kept but "
                             "not cached\n")

    def get(self, key: str, problem: Problem) -> Solution | None:
        """The stored Solution of ``key`` if it is intact and its code is unchanged, else None."""
        if not self.enabled or not self._path(key).exists():
            return None
        try:
            solution = load_solution(self._path(key))
        except Exception:  # a corrupt entry is a cache miss, not an error
            return None
        entry = solution.extra.get("cache_entry", {})
        u = solution.displacement
        intact = (
            solution.ok and entry.get("key") == key
            and entry.get("problem") == problem_digest(problem)
            and u is not None and u.shape == (problem.mesh.n_nodes, problem.dim)
            and entry.get("displacement") == content_digest(u)
            and isinstance(solution.extra.get("code_manifest"), dict)
            and solution.extra["code_manifest"]
        )
        if not intact or changed_source(solution.extra["code_manifest"]) is not None:
            return None
        return solution

    def put(self, key: str, solution: Solution, problem: Problem) -> None:
        """Store a successful Solution with what ``get`` verifies (never raises OSError).

        A Solution without the child's code manifest is not stored: nothing could tell
        when its code changed.
        """
        u = solution.displacement
        storable = (solution.ok and u is not None and u.shape == (problem.mesh.n_nodes, problem.dim)
                    and bool(np.isfinite(u).all()) and solution.extra.get("code_manifest"))
        if not self.enabled or not storable:
            return
        entry = {"key": key, "problem": problem_digest(problem), "displacement": content_digest(u)}
        stored = replace(solution, extra={**solution.extra, "cache_entry": entry})
        try:
            save_solution(self._path(key), stored)
        except OSError as error:
            self._warn_unwritable(error)

    def _derived_path(self, key: str, name: str) -> Path:
        return self.directory / f"{key}.{name}.json"

    def get_derived(self, key: str, name: str) -> dict | None:
        """The values stored under ``key`` if the record is intact (its digest matches)."""
        if not self.enabled or not self._derived_path(key, name).exists():
            return None
        try:
            record = json.loads(self._derived_path(key, name).read_text())
            if record["key"] == key and record["digest"] == _record_digest(key, record["values"]):
                return record["values"]
        except (OSError, ValueError, TypeError, KeyError):
            pass
        return None

    def put_derived(self, key: str, name: str, values: dict) -> None:
        """Store ``values`` with their key and digest (never raises OSError)."""
        if not self.enabled:
            return
        record = json.dumps({"key": key, "values": values, "digest": _record_digest(key, values)})
        try:
            atomic_write(self._derived_path(key, name),
                         lambda stream: stream.write(record.encode()))
        except OSError as error:
            self._warn_unwritable(error)

    def fetch_plot(self, digest: str, path: Path) -> bool:
        """Copy the stored plot ``digest`` to ``path``; False when there is none."""
        stored = self.plot_directory / f"{digest}.png"
        if not self.enabled or not stored.is_file():
            return False
        try:
            path.write_bytes(stored.read_bytes())
        except OSError:
            return False
        return True

    def store_plot(self, digest: str, path: Path) -> None:
        """Keep the plot at ``path`` as ``digest`` (never raises OSError)."""
        if not self.enabled:
            return
        try:
            atomic_write(self.plot_directory / f"{digest}.png",
                         lambda stream: stream.write(path.read_bytes()))
        except OSError as error:
            self._warn_unwritable(error)
