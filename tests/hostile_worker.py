"""A worker process for the hostile-input property tests (``tests/test_hostile_tasks.py``).

It reads one JSON request a line on stdin and answers one JSON line on stdout, so that a test can
try hundreds of inputs in one process whose memory the test bounds (``RLIMIT_DATA``, set by the
parent before this starts): an allocation past the bound aborts the worker, which the test sees
as a dead worker rather than as a machine that swaps. Requests:

- ``{"task": PATH}``: ``BaselineRun(PATH)`` and its first steps, then one step of
  ``gym.make("TandemLift/Follower-v0", scenario=PATH)``;
- ``{"policy": FOLDER, "role": ROLE}``: ``load_trained(FOLDER, ROLE)``.

An answer is ``{"ok": ...}`` with what was flown, or ``{"error": TYPE, "message": ...}`` for an
exception, each with ``peak_rss_mib``, the worker's peak resident memory so far.
"""

from __future__ import annotations

import json
import resource
import sys
import traceback

#: Simulated seconds of a task's first steps.
FIRST_STEPS = 0.05


def _peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _task(path: str) -> dict:
    import gymnasium as gym

    from tandemlift import _core

    run = _core.BaselineRun(path, seed=0)
    duration = run.duration
    run.advance(FIRST_STEPS)
    rows = len(run.trace()["t"])
    metrics = run.metrics()
    env = gym.make("TandemLift/Follower-v0", scenario=path, disable_env_checker=True)
    try:
        env.reset(seed=0)
        env.step(env.action_space.sample() * 0)
    finally:
        env.close()
    return {
        "duration": duration,
        "time": run.time,
        "rows": rows,
        "metrics_duration": metrics["duration"],
    }


def _policy(folder: str, role: str) -> dict:
    from tandemlift.policy_files import load_trained

    policy = load_trained(folder, role)
    return {"name": policy.name}


def main() -> None:
    import tandemlift  # noqa: F401  (registers the envs once)

    for line in sys.stdin:
        request = json.loads(line)
        try:
            if "task" in request:
                answer = {"ok": _task(request["task"])}
            else:
                answer = {"ok": _policy(request["policy"], request["role"])}
        except Exception as exc:  # the test judges the type and the message
            answer = {
                "error": type(exc).__name__,
                "mro": [c.__name__ for c in type(exc).__mro__],
                "message": str(exc),
                "traceback": traceback.format_exc(),
            }
        answer["peak_rss_mib"] = _peak_rss_mib()
        sys.stdout.write(json.dumps(answer) + "\n")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
