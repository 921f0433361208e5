"""Whether the column-generation bound pays at the nodes of the branch and bound: a measurement.

On instances the benchmark proved optimal (their optimum ``U``), every node of the search tree ``depth`` actions
below the root is bounded twice: by the search's own bound (:func:`mrta.bounds.node.lower_bound`, microseconds)
and by the column generation from that state (:func:`mrta.bounds.colgen.bound_from_state`, a linear program a
round). A node whose column-generation bound reaches ``U`` and whose own bound does not is one the column
generation would cut; the nodes the search spends below it (searched from it with ``U`` as its incumbent, so that
it only has to prove nothing beats ``U`` there) are what the cut saves. It pays where those nodes take longer than
the column generation at every node of that depth.

``python -m mrta.exact.node_colgen 3x3 --count 5 --depth 1`` prints one row per instance and the totals.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

from mrta.bounds.colgen import bound_from_state
from mrta.bounds.node import lower_bound, tables
from mrta.exact.brute import children
from mrta.exact.protocol import load
from mrta.exact.search import TOLERANCE, search_from
from mrta.execution import model_from_dict
from mrta.generate import instance_set, parse_scale
from mrta.sim import MRTAEnv


@dataclass(frozen=True)
class NodeCut:
    """One instance's nodes at one depth."""

    instance: int
    nodes: int
    """Nodes at the depth (every action sequence of that length the simulator accepts)."""
    cut_by_search: int
    """Of them, those the search's own bound already cuts (``>= U``)."""
    cut_by_colgen_only: int
    """Those only the column-generation bound cuts."""
    saved_nodes: int
    """The search's nodes below those (each searched with ``U`` as its incumbent until it proves it)."""
    saved_seconds: float
    """Their CPU seconds."""
    colgen_seconds: float
    """The column generation's CPU seconds at every node of the depth."""


def _nodes_at(env: MRTAEnv, depth: int) -> list[MRTAEnv]:
    if depth == 0 or env.done:
        return [env]
    return [node for twin in children(env) for node in _nodes_at(twin, depth - 1)]


def measure(scale: str, path: str, count: int, depth: int, rounds: int = 300, budget: int = 8_000_000
            ) -> list[NodeCut]:  # fmt: skip
    """:class:`NodeCut` per instance of the benchmark file ``path`` proven optimal, its first ``count``."""
    data = load(path)
    model = model_from_dict(data["settings"]["model"])
    robots, groups = parse_scale(scale)
    proven = [r for r in data["instances"] if r["status"] == "optimal"][:count]
    instances = instance_set("test", robots, groups, max(r["instance"] for r in proven) + 1)
    out = []
    warm = MRTAEnv(instances[0], model, record_schedule=False)
    warm.reset(seed=0)
    search_from(warm, (float(proven[0]["objective"]), ()), 1)  # compiled (or loaded) before anything is timed
    for row in proven:
        instance, upper = instances[row["instance"]], float(row["objective"])
        env = MRTAEnv(instance, model, record_schedule=False)
        env.reset(seed=0)
        tb = tables(instance, env.core_state()[1])
        nodes = [n for n in _nodes_at(env, depth) if not n.done]
        by_search = only = saved = 0
        saved_seconds = colgen_seconds = 0.0
        for node in nodes:
            state, static = node.core_state()
            if lower_bound(state, static, tb) >= upper * instance.num_groups * (1 - TOLERANCE):
                by_search += 1
                continue
            started = time.process_time()  # CPU seconds: the same whatever else the machine runs
            found = bound_from_state(node, upper, rounds=rounds)
            colgen_seconds += time.process_time() - started
            if found is not None and found.bound >= upper * (1 - TOLERANCE):
                only += 1
                started = time.process_time()
                saved += search_from(node, (upper, ()), budget).nodes
                saved_seconds += time.process_time() - started
        out.append(NodeCut(row["instance"], len(nodes), by_search, only, saved, saved_seconds, colgen_seconds))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mrta.exact.node_colgen", description=__doc__.split("\n")[0])
    parser.add_argument("scale")
    parser.add_argument("--file", help="the benchmark file (default results/exact/SCALE.json)")
    parser.add_argument("--count", type=int, default=5, help="its first proven instances (default 5)")
    parser.add_argument("--depth", type=int, default=1, help="actions below the root (default 1)")
    args = parser.parse_args(argv)
    rows = measure(args.scale, args.file or f"results/exact/{args.scale}.json", args.count, args.depth)
    print("instance  nodes  cut by the search  cut by colgen only  nodes saved  seconds saved  colgen seconds")
    for r in rows:
        print(f"{r.instance:>8}  {r.nodes:>5}  {r.cut_by_search:>17}  {r.cut_by_colgen_only:>18}  "
              f"{r.saved_nodes:>11,}  {r.saved_seconds:>13.1f}  {r.colgen_seconds:>14.1f}")  # fmt: skip
    saved, cost = sum(r.saved_seconds for r in rows), sum(r.colgen_seconds for r in rows)
    print(f"total: {sum(r.saved_nodes for r in rows):,} nodes saved in {saved:.1f} s, colgen {cost:.1f} s: "
          f"{'pays' if saved > cost else 'does not pay'} at depth {args.depth}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
