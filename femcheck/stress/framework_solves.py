"""The nonlinear studies' solves through every framework that can do them, each isolated.

``capable_adapters(laws)`` names the registered adapters that are available here and list
every law of ``laws`` among their capabilities (so an adapter that gains ``stvk`` or
``neo_hookean`` joins the studies without a change here); ``solve_specs`` runs each
(adapter, spec) on a warm worker of ``adapters.worker_pool`` with ``run_isolated``'s
contract: a crash or hang of one framework is a failed Solution, the others' are kept.
"""

from __future__ import annotations

from femcheck.contracts.solution import Solution

#: seconds one isolated solve of these small problems may take (imports included)
SOLVE_TIMEOUT = 300.0


def capable_adapters(laws: tuple[str, ...], adapters: tuple[str, ...] | None = None
                     ) -> list[str]:
    """The adapters (the registry's order, the oracle first) that are available and have
    every capability in ``laws``; ``adapters`` (registered names or "module:Class") replaces
    the registry."""
    from femcheck.adapters import ADAPTERS, get_adapter

    names = list(ADAPTERS) if adapters is None else list(adapters)
    capable = []
    for name in names:
        adapter = get_adapter(name)
        if set(laws) <= set(adapter.capabilities) and adapter.available()[0]:
            capable.append(name)
    return capable


def solve_specs(runs: list[tuple[str, dict]], timeout: float = SOLVE_TIMEOUT
                ) -> list[Solution]:
    """The Solution of each (adapter, spec), in order, every one in an isolated worker."""
    from femcheck.adapters.worker_pool import WorkerPool

    with WorkerPool() as pool:
        return [pool.solve(adapter, spec, {}, timeout=timeout) for adapter, spec in runs]
