"""Random search over the communicating follower's formation gains, scored as the baseline's.

The communicating pair (``[task.follower] law = "formation"``,
``baselines/src/formation_control.rs``) adds three gains to the paper's pair: k_p, k_v and k_a.
They are searched the way
``scripts/gain_search.py`` searched the paper's: log-uniform factors around a start (k_a
uniform in [0, 1]), each candidate flown on ``figure8`` and ``noise3`` with a perfect link
(``[link] enabled = true``, no latency, no loss) on the same seeds, with the same score (the
mean of the six figure-8 RMSEs over the paper's figures, plus noise3's x_e and y_e over the
paper's row, plus 10 per failed run). Every other gain is the tuned set's, as the silent pair
flies it. Prints the best candidates as JSON lines; the kept gains are the defaults of
``FormationGains`` (``docs/PRICE_OF_SILENCE.md`` lists the pass).

``python scripts/formation_search.py --candidates 32 --seeds 0 1``
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from gain_search import NOISE3, PAPER  # noqa: E402

from tandemlift import _core  # noqa: E402

START = {"k_p": 1.0, "k_v": 0.7, "k_a": 0.5}


def task_file(folder: Path, scenario: str, gains: dict[str, float] | None) -> Path | str:
    """``scenario`` with a perfect link and the communicating follower of ``gains`` (None: the
    silent paper's pair, the named scenario itself)."""
    if gains is None:
        return scenario
    lines = [f'extends = "{scenario}"', "", "[link]", "enabled = true", "", "[task.follower]"]
    lines.append('law = "formation"')
    lines += [f"{k} = {v!r}" for k, v in gains.items()]
    name = "_".join(f"{k}{v:.6g}" for k, v in gains.items())
    path = folder / f"{scenario}_{name}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def fly(path: Path | str, seed: int) -> dict:
    run = _core.BaselineRun(str(path), seed)
    run.advance(1e9)
    return run.metrics()


def score(folder: Path, gains: dict[str, float] | None, seeds: list[int]) -> tuple[float, dict]:
    """The score of ``scripts/gain_search.py``'s ``score`` for these formation gains (None: the
    silent pair's)."""
    fails, summary = 0, {}
    for seed in seeds:
        m = fly(task_file(folder, "figure8", gains), seed)
        fails += m["failure"] is not None
        for k in PAPER:
            summary[k] = summary.get(k, 0.0) + m["rmse"][k] / len(seeds)
        n = fly(task_file(folder, "noise3", gains), seed)
        fails += n["failure"] is not None
        for k in NOISE3:
            summary["n3_" + k] = summary.get("n3_" + k, 0.0) + n["rmse"][k] / len(seeds)
    total = sum(summary[k] / p for k, p in PAPER.items()) / len(PAPER)
    total += sum(summary["n3_" + k] / p for k, p in NOISE3.items()) / len(NOISE3)
    summary["failures"] = fails
    return total + 10.0 * fails, summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--candidates", type=int, default=32)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--spread", type=float, default=4.0, help="max factor from the start")
    ap.add_argument("--rng", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--around", help="JSON object of gains to search around (default: START)")
    args = ap.parse_args()
    base = dict(START)
    if args.around:
        base.update(json.loads(args.around))
    rng = random.Random(args.rng)
    cands = [dict(base)]
    for _ in range(args.candidates - 1):
        c = {k: base[k] * args.spread ** rng.uniform(-1, 1) for k in ("k_p", "k_v")}
        c["k_a"] = rng.uniform(0.0, 1.0)
        cands.append(c)
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(args.workers) as pool:
        folder = Path(tmp)
        results = list(pool.map(lambda c: (*score(folder, c, args.seeds), c), cands))
    results.sort(key=lambda r: r[0])
    for s, summary, cand in results[:10]:
        print(json.dumps({"score": round(s, 4), "metrics": summary, "gains": cand}))
    start = next(r for r in results if r[2] == base)
    print(json.dumps({"start": [round(start[0], 4), start[1]]}))
    with tempfile.TemporaryDirectory() as tmp:
        silent = score(Path(tmp), None, args.seeds)
    print(json.dumps({"silent": [round(silent[0], 4), silent[1]]}))


if __name__ == "__main__":
    main()
