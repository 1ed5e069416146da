"""Training sweeps on Ray Tune: one training per (config point, seed) trial, with a final
evaluation of each trial and a summary table.

    python -m tandemlift.train.sweep CONFIG --seeds 0-9 [--grid KEY=V1,V2 ...] [--set KEY=V ...]
        [--trainer ppo|team|SCRIPT] [--out DIR] [--ray [ADDRESS]] [--cpus-per-trial N]
        [--max-concurrent N] [--eval-scenarios S1,S2,...] [--eval-seeds SEEDS]

* **Trials.** The grid is every ``--grid`` value combination times every seed (``--seeds``:
  ``10`` is 0-9, ``3-5`` or ``1,4,7``, as ``tandemlift evaluate --seeds``). A key is a config
  key, ``TABLE.KEY`` (``ppo.learning_rate``); values are TOML values (``1e-4,3e-4``,
  ``"random","figure8"``, ``[64,64],[128,128]``; a bare word is a string). ``--set KEY=V``
  fixes a key in every trial (``--set ppo.total_timesteps=100000``). Each trial's config is the
  file with these applied; before anything starts, every trial's config is checked by the
  trainer's own config class (an unknown key or a bad value stops the sweep at once).
* **Trainers.** ``ppo`` (:mod:`tandemlift.train.ppo`, called in the trial's process as
  ``ppo.main(argv)``) or ``team`` (:mod:`tandemlift.train.team`, run as a child process,
  ``python -m tandemlift.train.team``), or any script that follows their command line,
  ``SCRIPT CONFIG --out DIR --seed N --no-progress --tensorboard DIR`` (run as a child process
  of the trial). Whatever policy folders the trainer writes (one, or
  one per role like the team trainer's ``leader/`` and ``follower/``) are evaluated.
* **Resources.** Each trial holds ``--cpus-per-trial`` CPUs (default 1); its native batch
  (``RAYON_NUM_THREADS``) and PyTorch use that many threads, so concurrent trials do not
  oversubscribe a node; the trainers themselves train with one PyTorch thread
  (``tandemlift.train.ppo.TORCH_THREADS``, ``[mappo] torch_threads``). ``--ray`` (no
  address, the default) starts a private local Ray on all cores; ``--ray ADDRESS`` uses the
  cluster there (docs/RAY.md).
* **One folder.** ``--out`` (default ``sweeps/<config name>``) is the Tune experiment: per
  trial ``trial_NNN_.../`` with Tune's ``params.json``, ``result.json``, ``progress.csv`` and
  ``checkpoint_000000/``, the trained policy folder(s) (``training.json``, ``policy.pth``,
  ``normalization.json``, SB3's or skrl's checkpoint files, ``trial_config.toml`` and
  ``evaluation/``); beside them ``sweep.json`` (this sweep: command, config, grid, seeds) and
  ``summary.csv`` / ``summary.md``. On a cluster of several machines, ``--out`` must be on a
  file system every node mounts at the same path (Tune writes the checkpoints from the node
  that trained them).
* **Resumable.** Ctrl-C stops the sweep (Tune saves its state; exit 130); the same command
  again resumes it: finished trials are kept, unfinished and errored ones are run again from
  their start (a trial is seeded, so a rerun is the same training). A trial whose worker dies is
  retried up to twice. A different sweep in an existing folder is refused.
* **Final evaluation.** Each trained policy flies ``--eval-scenarios`` (default
  ``noise1,noise2,noise3``) x ``--eval-seeds`` (default ``5``: 0-4) in its role, with the
  baseline partner (``tandemlift.evaluate``); a team trainer's ``leader/`` and ``follower/``
  fly together on the two-agent env (``tandemlift.pairing``). The trial reports the mean RMSEs
  and the failure rate over those episodes, and the summary table has one row per trial.
"""

from __future__ import annotations

import argparse
import copy
import ctypes
import importlib
import itertools
import json
import math
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10: the same parser, from PyPI (requirements.txt)
    import tomli as tomllib

#: ``--trainer`` names: the trainer's module, and the module and class that check its config.
TRAINERS = {
    "ppo": ("tandemlift.train.ppo", "tandemlift.train.config", "TrainConfig"),
    "team": ("tandemlift.train.team", "tandemlift.train.team_config", "TeamConfig"),
}
#: Trainers called in the trial's own process (their ``main(argv)`` records ``argv`` as the
#: command); any other runs as a child process, exactly as from a shell.
IN_PROCESS = {"tandemlift.train.ppo"}
#: The module a sweep is started as (``python -m``), recorded in its command.
MODULE = "tandemlift.train.sweep"
METRICS = ("x_e", "y_e", "theta_e", "eta1", "eta2")
SWEEP_FILE = "sweep.json"
EXIT_SIGINT = 130


# --- The sweep's trials ---------------------------------------------------------------------------


def parse_value(text: str) -> Any:
    """A TOML value (``3e-4``, ``true``, ``"random"``, ``[64, 64]``); a bare word is a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_values(text: str) -> list[Any]:
    """``V1,V2,...`` as TOML values: commas inside brackets or quotes do not split."""
    try:
        return tomllib.loads(f"v = [{text}]")["v"]
    except tomllib.TOMLDecodeError:
        return [parse_value(v.strip()) for v in text.split(",")]


def key_values(text: str, many: bool) -> tuple[str, Any]:
    """``TABLE.KEY=V`` (``many``: ``V1,V2,...``) as ``(key, value or values)``."""
    key, sep, values = text.partition("=")
    key = key.strip()
    if not sep or not re.fullmatch(r"[A-Za-z_][\w-]*(\.[A-Za-z_][\w-]*)+", key):
        raise argparse.ArgumentTypeError(f"{text!r}: expected TABLE.KEY=VALUE (ppo.gamma=0.98)")
    if many:
        parsed = parse_values(values)
        if not parsed:
            raise argparse.ArgumentTypeError(f"{text!r}: no values")
        return key, parsed
    return key, parse_value(values.strip())


def with_overrides(config: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """A deep copy of ``config`` (a TOML document) with every dotted key of ``overrides`` set."""
    out = copy.deepcopy(config)
    for key, value in overrides.items():
        *tables, last = key.split(".")
        node = out
        for t in tables:
            node = node.setdefault(t, {})
            if not isinstance(node, dict):
                raise ValueError(f"{key}: {t} is not a table")
        node[last] = value
    return out


def toml_text(doc: dict[str, Any]) -> str:
    """A TOML document of tables of scalars and lists (what the training configs hold)."""

    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            return (
                repr(v) if math.isfinite(v) else ("nan" if v != v else f"{'-' if v < 0 else ''}inf")
            )
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        raise ValueError(f"cannot write {v!r} as TOML")

    lines: list[str] = []

    def table(name: str, d: dict[str, Any]) -> None:
        scalars = {k: v for k, v in d.items() if not isinstance(v, dict)}
        if name:
            lines.append(f"[{name}]")
        lines.extend(f"{k} = {value(v)}" for k, v in scalars.items())
        lines.append("")
        for k, v in d.items():
            if isinstance(v, dict):
                table(f"{name}.{k}" if name else k, v)

    table("", doc)
    return "\n".join(lines).strip() + "\n"


def trainer_of(name: str) -> str:
    """``--trainer``'s value as the sweep records it: a known trainer's module, else the
    script's absolute path."""
    return TRAINERS[name][0] if name in TRAINERS else str(Path(name).resolve())


def check_config(trainer: str, doc: dict[str, Any]) -> None:
    """Checks a trial's config with the trainer's own config class (when it is a known one)."""
    known = {m: (c, cls) for m, c, cls in TRAINERS.values()}
    if trainer not in known:
        return
    module, cls = known[trainer]
    getattr(importlib.import_module(module), cls).from_dict(doc)


def points(grid: dict[str, list[Any]]) -> list[dict[str, Any]]:
    """Every combination of the grid's values (one empty point without a grid)."""
    keys = list(grid)
    return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*grid.values())]


# --- One trial (runs in a Ray worker) -------------------------------------------------------------


def _die_with_parent() -> None:
    """In a trainer's child process: killed when the trial's worker dies (Linux)."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except OSError:  # pragma: no cover - not Linux
        pass


def run_trainer(trainer: str, argv: list[str]) -> None:
    """Runs ``trainer`` (a module of :data:`TRAINERS` or a script path) on ``argv``."""
    if trainer in IN_PROCESS:
        code = importlib.import_module(trainer).main(argv)
        if code:
            raise RuntimeError(f"{trainer} exited with {code}")
        return
    command = ["-m", trainer] if trainer in {m for m, _, _ in TRAINERS.values()} else [trainer]
    subprocess.run([sys.executable, *command, *argv], check=True, preexec_fn=_die_with_parent)


def policy_folders(out: Path) -> list[Path]:
    """The policy folders a trainer wrote: ``out`` itself, or its sub-folders with a
    ``training.json`` (the team trainer's ``leader/`` and ``follower/``)."""
    if (out / "training.json").is_file():
        return [out]
    return sorted(p for p in out.iterdir() if (p / "training.json").is_file())


def evaluate_folder(folder: Path, scenarios: list[str], seeds: list[int]) -> dict[str, float]:
    """The policy in ``folder`` in its role against the baseline partner: mean RMSEs over the
    episodes and the failure rate; the tables and plots go to ``folder/evaluation``."""
    from tandemlift import evaluate as ev
    from tandemlift import policy_files as pf
    from tandemlift.roles import ROLE_OF_ENV_ID

    record = json.loads((folder / "training.json").read_text())
    role = ROLE_OF_ENV_ID[record["config"]["env"]["id"]]
    policy = pf.load_trained(folder, role)
    episodes, _ = ev.evaluate(role, [policy], scenarios, seeds, out=folder / "evaluation")
    return _means(episodes)


def evaluate_pair(out: Path, scenarios: list[str], seeds: list[int]) -> dict[str, float]:
    """A co-trained pair (``out/leader``, ``out/follower``) flown together on the two-agent env
    (:mod:`tandemlift.pairing`): mean RMSEs and failure rate; tables in ``out/evaluation``."""
    from tandemlift import evaluate as ev
    from tandemlift import grid, pairing
    from tandemlift.seats import load_seats

    leaders = load_seats([str(out / "leader")], "leader")
    followers = load_seats([str(out / "follower")], "follower")
    jobs = pairing.team_jobs(leaders, followers, scenarios, seeds)
    episodes = ev.episodes_of(grid.run(jobs))
    ev.write_outputs(episodes, out / "evaluation")
    return _means(episodes)


def _means(episodes: list) -> dict[str, float]:
    out = {m: float(sum(e.rmse[m] for e in episodes) / len(episodes)) for m in METRICS}
    out["failure_rate"] = sum(e.failure is not None for e in episodes) / len(episodes)
    return out


def train_trial(config: dict[str, Any], spec: dict[str, Any]) -> None:
    """The Tune trainable: writes the trial's config, trains, evaluates, reports the metrics
    with the policy folder(s) as the trial's checkpoint."""
    from ray import tune

    cpus = str(max(int(spec["cpus_per_trial"]), 1))
    os.environ["RAYON_NUM_THREADS"] = cpus  # before the first batch step of this process
    os.environ["OMP_NUM_THREADS"] = cpus
    os.chdir(spec["cwd"])  # relative scenario and config paths as on the driver
    import torch

    torch.set_num_threads(int(cpus))
    point = {k: v for k, v in config.items() if k != "seed"}
    doc = with_overrides(spec["config"], {**spec["overrides"], **point})
    work = Path(tempfile.mkdtemp(prefix="sweep_trial_"))
    try:
        policy = work / "policy"
        policy.mkdir()
        cfg_file = work / f"{spec['config_name']}.toml"
        cfg_file.write_text(toml_text(doc))
        shutil.copy(cfg_file, policy / "trial_config.toml")
        argv = [str(cfg_file), "--out", str(policy), "--seed", str(config["seed"])]
        argv += ["--no-progress", "--tensorboard", str(policy / "tensorboard")]
        t0 = time.perf_counter()
        run_trainer(spec["trainer"], argv)
        metrics: dict[str, Any] = {"train_wall_s": time.perf_counter() - t0}
        folders = policy_folders(policy)
        pair = [f.name for f in folders] == ["follower", "leader"]
        for folder in folders:
            record = json.loads((folder / "training.json").read_text())
            curve = record.get("curve") or [{}]
            prefix = "" if folder == policy else f"{folder.name}/"
            metrics[f"{prefix}timesteps"] = record.get("total_timesteps")
            metrics[f"{prefix}final_return"] = curve[-1].get("mean_return", math.nan)
            if not pair:
                evaluation = evaluate_folder(folder, spec["eval_scenarios"], spec["eval_seeds"])
                metrics.update({f"{prefix}eval_{k}": v for k, v in evaluation.items()})
        if pair:  # the team trainer's two actors: flown together, as they were trained
            evaluation = evaluate_pair(policy, spec["eval_scenarios"], spec["eval_seeds"])
            metrics.update({f"eval_{k}": v for k, v in evaluation.items()})
        tune.report(metrics, checkpoint=tune.Checkpoint.from_directory(str(policy)))
    finally:
        shutil.rmtree(work, ignore_errors=True)


# --- The driver -----------------------------------------------------------------------------------


def trial_dirname(trial: Any) -> str:
    """``trial_NNN_seedS_key=value...``: readable, unique (the trial's number), path-safe."""
    cfg = dict(trial.config)
    parts = [f"seed{cfg.pop('seed')}"] + [f"{k.split('.')[-1]}={v}" for k, v in cfg.items()]
    name = f"trial_{trial.trial_id.split('_')[-1]}_" + "_".join(parts)
    return re.sub(r"[^\w.=-]+", "-", name)[:120]


def _announce_callback(total: int):
    from ray import tune

    class Announce(tune.Callback):
        """One line per trial start, end and error (Tune's own tables are off)."""

        def __init__(self) -> None:
            self.finished = 0

        def on_trial_start(self, iteration, trials, trial, **info):
            print(f"sweep: started {trial_dirname(trial)}", flush=True)

        def on_trial_complete(self, iteration, trials, trial, **info):
            self.finished += 1
            m = trial.last_result or {}
            evals = " ".join(f"{k} {v:.3f}" for k, v in m.items() if k.endswith("eval_x_e"))
            print(
                f"sweep: finished {trial_dirname(trial)} ({self.finished} this run, "
                f"{total} in the sweep) {evals}",
                flush=True,
            )

        def on_trial_error(self, iteration, trials, trial, **info):
            print(f"sweep: trial {trial_dirname(trial)} failed", flush=True)

    return Announce()


def summary_rows(results: Any, grid_keys: list[str]) -> list[dict[str, Any]]:
    """One row per trial, in trial order: seed, the grid point, the reported metrics (empty for
    a trial that did not finish), its status and checkpoint."""
    rows = []
    for r in sorted(results, key=lambda r: Path(r.path).name):
        row: dict[str, Any] = {"trial": Path(r.path).name, "seed": r.config.get("seed")}
        row.update({k: r.config.get(k) for k in grid_keys})
        metrics = r.metrics or {}
        done = r.error is None and "train_wall_s" in metrics
        row["status"] = "done" if done else ("error" if r.error else "unfinished")
        for k, v in metrics.items():
            if isinstance(v, (int, float)) and (
                k.endswith(("timesteps", "final_return", "train_wall_s")) or "eval_" in k
            ):
                row[k] = v
        row["checkpoint"] = r.checkpoint.path if r.checkpoint else ""
        rows.append(row)
    return rows


def markdown(rows: list[dict[str, Any]]) -> str:
    keys = list(dict.fromkeys(k for r in rows for k in r if k != "checkpoint"))

    def cell(v: Any) -> str:
        if isinstance(v, float):  # 3 decimals, small values (learning rates) in 3 digits
            if not math.isfinite(v):
                return "-"
            return f"{v:.0f}" if abs(v) >= 1e4 else f"{v:.3g}" if 0 < abs(v) < 0.01 else f"{v:.3f}"
        return "-" if v is None else str(v)

    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(cell(r.get(k)) for k in keys) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def write_summary(rows: list[dict[str, Any]], out: Path) -> None:
    import csv

    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(out / "summary.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    (out / "summary.md").write_text(markdown(rows))


def build_parser() -> argparse.ArgumentParser:
    from tandemlift.cli import parse_seeds

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("config", help="the trainer's TOML config (train/configs/*.toml)")
    p.add_argument("--seeds", type=parse_seeds, required=True, help="`10` (0-9), `3-5`, `1,4`")
    p.add_argument("--grid", type=lambda t: key_values(t, True), action="append", default=[])
    p.add_argument("--set", type=lambda t: key_values(t, False), action="append", default=[])
    p.add_argument("--trainer", default="ppo", help="ppo (default), team, or a script path")
    p.add_argument("--out", default=None, help="the sweep folder (default sweeps/<config>)")
    p.add_argument("--ray", nargs="?", const="local", default="local", metavar="ADDRESS")
    p.add_argument("--cpus-per-trial", type=int, default=1)
    p.add_argument(
        "--max-concurrent",
        type=int,
        default=None,
        help="trials at once (default: as the CPUs allow)",
    )
    p.add_argument("--eval-scenarios", default="noise1,noise2,noise3")
    p.add_argument("--eval-seeds", type=parse_seeds, default=parse_seeds("5"))
    return p


def sweep_spec(args: argparse.Namespace, argv: list[str] | None) -> dict[str, Any]:
    """Everything that defines the sweep (``sweep.json``): a resumed sweep must have the same."""
    config_path = Path(args.config)
    with open(config_path, "rb") as f:
        config = tomllib.load(f)
    words = sys.argv[1:] if argv is None else argv
    return {
        "command": " ".join(["python", "-m", MODULE, *(shlex.quote(str(w)) for w in words)]),
        "config_file": str(config_path),
        "config_name": config_path.stem,
        "config": config,
        "trainer": trainer_of(args.trainer),
        "seeds": args.seeds,
        "grid": dict(args.grid),
        "overrides": dict(args.set),
        "eval_scenarios": [s for s in args.eval_scenarios.split(",") if s],
        "eval_seeds": args.eval_seeds,
        "cpus_per_trial": args.cpus_per_trial,
        "cwd": os.getcwd(),
    }


_SAME_SWEEP = ("config", "trainer", "seeds", "grid", "overrides", "eval_scenarios", "eval_seeds")


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        spec = sweep_spec(args, argv)
    except (OSError, ValueError) as exc:
        parser.error(f"{args.config}: {exc}")
    trainer = spec["trainer"]
    if args.trainer not in TRAINERS and not Path(trainer).is_file():
        parser.error(f"--trainer {args.trainer}: no script {trainer}")
    trial_points = points(spec["grid"])
    for point in trial_points:  # every trial's config checked before anything starts
        try:
            check_config(trainer, with_overrides(spec["config"], {**spec["overrides"], **point}))
        except ValueError as exc:
            parser.error(f"the trial {point or ''} config: {exc}")
    out = Path(args.out or Path("sweeps") / spec["config_name"]).resolve()
    total = len(trial_points) * len(spec["seeds"])

    from ray import tune

    from tandemlift import grid

    if __name__ != "__main__":  # imported (tests): the workers cannot import this module
        import ray.cloudpickle

        ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    resumed = tune.Tuner.can_restore(str(out))
    if resumed:
        old = json.loads((out / SWEEP_FILE).read_text())
        if any(old.get(k) != spec[k] for k in _SAME_SWEEP):
            parser.error(f"{out} holds another sweep ({old['command']}); choose another --out")
    else:
        out.mkdir(parents=True, exist_ok=True)
        (out / SWEEP_FILE).write_text(json.dumps(spec, indent=2) + "\n")
    connected = grid.connect(args.ray)
    try:
        trainable = tune.with_resources(
            tune.with_parameters(train_trial, spec=spec), {"cpu": args.cpus_per_trial}
        )
        if resumed:
            print(f"sweep: resuming {out}", flush=True)
            tuner = tune.Tuner.restore(
                str(out), trainable, resume_unfinished=True, restart_errored=True
            )
        else:
            space = {"seed": tune.grid_search(spec["seeds"])}
            space.update({k: tune.grid_search(v) for k, v in spec["grid"].items()})
            tuner = tune.Tuner(
                trainable,
                param_space=space,
                tune_config=tune.TuneConfig(
                    max_concurrent_trials=args.max_concurrent, trial_dirname_creator=trial_dirname
                ),
                run_config=tune.RunConfig(
                    name=out.name,
                    storage_path=str(out.parent),
                    verbose=0,
                    failure_config=tune.FailureConfig(max_failures=2),
                    callbacks=[_announce_callback(total)],
                ),
            )
        print(f"sweep: {total} trials -> {out}", flush=True)
        results = tuner.fit()
        rows = summary_rows(results, list(spec["grid"]))
    finally:
        if connected:
            import ray

            ray.shutdown()
    write_summary(rows, out)
    print(markdown(rows))
    unfinished = [r for r in rows if r["status"] != "done"]
    if unfinished:
        print(
            f"sweep: {len(unfinished)} of {len(rows)} trials not done; the same command resumes "
            f"the sweep in {out}",
            file=sys.stderr,
        )
        return EXIT_SIGINT if any(r["status"] == "unfinished" for r in unfinished) else 1
    print(f"sweep: wrote {out}/summary.csv and summary.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
