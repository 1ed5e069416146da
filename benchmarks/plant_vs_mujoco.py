#!/usr/bin/env python3
"""One plant step of TandemLift against MuJoCo's Euler step of the same system, in one run.

The MuJoCo model is the peer model of ``shared/peers/mujoco_tandem.py`` (two free 0.68 kg
quadrotors, a free 0.5 kg, 1 m bar, two 0.18 m one-sided tendon cables, dt 1 ms, contacts off),
stepped in C (``mj_step(m, d, nstep)``) with the default semi-implicit Euler integrator, the
hover force held in ``xfrc_applied``. The TandemLift side is the plant benchmark binary
(``cargo bench -p tandemlift-env --bench plant``) in its timing-only mode
(``TL_PLANT_BENCH_STEPS=N``), which prints one JSON line: the plant step, the bare Rapier world of
the same bodies and ropes, and one 10 ms sim control period, each the median of interleaved
repeats. Both sides run alternately ``--rounds`` times and the ratio is the median of the
per-round ratios, so they see the same machine state (the machine is shared: quote ratios).

Many copies: the plant's per-system step with 64 plants in one shared Rapier world on one thread
(the native batch's arrangement: each plant's half-steps around one world step) against MuJoCo's
per-copy step of 64 copies through ``mujoco.batch.Batch`` with ``nthread=1`` (as in the peer's
``bench_batch``, 10 steps a call), in the same rounds; and 64 plants each in its own world.

MuJoCo is a benchmark-only dependency and is not among the package's requirements: install it
by hand (``.venv/bin/python -m pip install mujoco``). Without it the script says so and exits 0.

    .venv/bin/python benchmarks/plant_vs_mujoco.py [--rounds 5] [--steps 100000] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

G = 9.81
M_QUAD = 0.68
M_BAR = 0.5
L_CABLE = 0.18
F_HOVER = (M_QUAD + M_BAR / 2) * G  # the upward force per quad that holds the system at rest


def _quad(i: int, x: str) -> str:
    """Quadrotor ``i`` at ``x`` along the bar: a free box with the site its cable hangs from."""
    return f"""    <body name="quad{i}" pos="{x} 0 {{zq}}">
      <freejoint name="quad{i}"/>
      <inertial pos="0 0 0" mass="0.68" diaginertia="0.007 0.007 0.012"/>
      <geom type="box" size="0.2 0.2 0.04"/>
      <site name="q{i}" pos="0 0 0" size="0.01"/>
    </body>
"""


def _cable(i: int) -> str:
    """Cable ``i``: a one-sided tendon from quadrotor ``i``'s site to the bar's end ``c{i}``."""
    return f"""    <spatial name="cable{i}" limited="true" range="0 0.18" width="0.003">
      <site site="q{i}"/>
      <site site="c{i}"/>
    </spatial>
"""


# The peer model (shared/peers/mujoco_tandem.py), Euler only; {zq} and {zb} are filled per run.
MJCF = (
    """
<mujoco model="tandem_bar">
  <compiler angle="radian"/>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="Euler">
    <flag contact="disable"/>
  </option>
  <default>
    <geom contype="0" conaffinity="0"/>
  </default>
  <worldbody>
"""
    + _quad(1, "-0.5")
    + _quad(2, "0.5")
    + """    <body name="bar" pos="0 0 {zb}">
      <freejoint name="bar"/>
      <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.083 0.083"/>
      <geom type="capsule" fromto="-0.5 0 0 0.5 0 0" size="0.015"/>
      <site name="c1" pos="-0.5 0 0" size="0.01"/>
      <site name="c2" pos="0.5 0 0" size="0.01"/>
    </body>
  </worldbody>
  <tendon>
"""
    + _cable(1)
    + _cable(2)
    + """  </tendon>
</mujoco>
"""
)


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def plant_binary() -> Path:
    """Builds the plant benchmark (release) and returns its executable."""
    cmd = [
        "cargo",
        "bench",
        "-p",
        "tandemlift-env",
        "--bench",
        "plant",
        "--no-run",
        "--message-format=json",
    ]
    out = subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True).stdout
    for line in out.splitlines():
        try:
            msg = json.loads(line)
        except json.JSONDecodeError:
            continue
        if (
            msg.get("reason") == "compiler-artifact"
            and msg.get("executable")
            and msg.get("target", {}).get("name") == "plant"
        ):
            return Path(msg["executable"])
    raise RuntimeError("cargo did not report the plant benchmark's executable")


def time_rust(binary: Path, steps: int) -> dict:
    env = dict(os.environ, TL_PLANT_BENCH_STEPS=str(steps))
    out = subprocess.run([str(binary)], env=env, check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def time_mujoco(mujoco, steps: int) -> float:
    """Seconds per mj_step in a C loop (after one warm-up run), Euler."""
    m = mujoco.MjModel.from_xml_string(MJCF.format(zq=1.0 + L_CABLE, zb=1.0))
    d = mujoco.MjData(m)
    q1 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "quad1")
    q2 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "quad2")
    best = []
    for rep in range(2):
        mujoco.mj_resetData(m, d)
        d.xfrc_applied[q1, 2] = F_HOVER
        d.xfrc_applied[q2, 2] = F_HOVER
        mujoco.mj_forward(m, d)
        t0 = time.perf_counter()
        mujoco.mj_step(m, d, steps)
        dt = time.perf_counter() - t0
        if rep > 0:
            best.append(dt / steps)
    return min(best)


def time_mujoco_batch(mujoco, nsim: int, steps: int, per_call: int = 10) -> float:
    """Seconds per copy-step of ``nsim`` copies in ``mujoco.batch.Batch`` on one thread, Euler
    (after one warm-up run)."""
    from mujoco import batch as mjbatch  # noqa: PLC0415 (benchmark-only dependency)

    m = mujoco.MjModel.from_xml_string(MJCF.format(zq=1.0 + L_CABLE, zb=1.0))
    q1 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "quad1")
    q2 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "quad2")
    b = mjbatch.Batch(m, nsim=nsim, nthread=1)
    best = []
    for rep in range(2):
        b.reset()
        xf = b.bind("xfrc_applied")
        xf[:] = 0.0
        xf[:, q1, 2] = F_HOVER
        xf[:, q2, 2] = F_HOVER
        calls = max(1, steps // per_call)
        t0 = time.perf_counter()
        for _ in range(calls):
            b.step(nstep=per_call)
        dt = time.perf_counter() - t0
        if rep > 0:
            best.append(dt / (calls * per_call * nsim))
    return min(best)


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=100_000, help="MuJoCo steps per round")
    ap.add_argument("--rust-steps", type=int, default=20_000, help="plant steps per repeat")
    ap.add_argument("--json", type=Path, help="also write the results here")
    args = ap.parse_args()
    try:
        import mujoco  # noqa: PLC0415 (benchmark-only dependency)
    except ImportError:
        print(
            "plant_vs_mujoco: mujoco is not installed; skipped "
            "(install it by hand for this benchmark: pip install mujoco)"
        )
        return 0
    log("building the plant benchmark ...")
    binary = plant_binary()
    rounds = []
    for r in range(args.rounds):
        mj = time_mujoco(mujoco, args.steps)
        mj64 = time_mujoco_batch(mujoco, 64, args.steps // 64)
        rust = time_rust(binary, args.rust_steps)
        row = {
            "mujoco_euler_step_us": mj * 1e6,
            "mujoco_batch64_copy_step_us": mj64 * 1e6,
            **rust,
            "plant_over_mujoco": rust["plant_step_us"] / (mj * 1e6),
            "bare_rapier_over_mujoco": rust["bare_rapier_step_us"] / (mj * 1e6),
            "shared64_over_mujoco_batch64": rust["shared64_plant_step_us"] / (mj64 * 1e6),
        }
        log(f"round {r}: " + ", ".join(f"{k} {v:.3f}" for k, v in row.items()))
        rounds.append(row)
    med = {k: statistics.median(row[k] for row in rounds) for k in rounds[0]}
    out = {
        "bench": "plant_vs_mujoco",
        "mujoco_version": mujoco.__version__,
        "rounds": args.rounds,
        "median": med,
        "per_round": rounds,
    }
    print(json.dumps(out))
    print(
        f"plant step {med['plant_step_us']:.3f} us, "
        f"bare Rapier {med['bare_rapier_step_us']:.3f} us, "
        f"MuJoCo Euler {med['mujoco_euler_step_us']:.3f} us: "
        f"plant/MuJoCo {med['plant_over_mujoco']:.3f}x, "
        f"Rapier/MuJoCo {med['bare_rapier_over_mujoco']:.3f}x (medians of {args.rounds} rounds)",
        file=sys.stderr,
    )
    print(
        f"64 copies, one thread: plant in a shared world {med['shared64_plant_step_us']:.3f} us "
        f"per system-step (each in its own world {med['own64_plant_step_us']:.3f} us), "
        f"mujoco.batch {med['mujoco_batch64_copy_step_us']:.3f} us per copy-step: "
        f"{med['shared64_over_mujoco_batch64']:.3f}x",
        file=sys.stderr,
    )
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
