"""The env classes' docstrings, in the sections of Gymnasium's own environments.

Each class's docstring holds its Description and placeholder lines (``{action_space}``, ...) in
the order of Gymnasium's sections (see ``gymnasium/envs/mujoco/hopper_v5.py``); :func:`document`
fills them at import. The shared prose is written once, here; the Observation Space tables and
the Arguments table are generated from the core's spec (``_core.env_spec``) and keyword table
(``_core.env_keywords``: defaults, types, units, ranges), so they cannot drift from the Rust
core.
"""

from __future__ import annotations

import inspect
import re
import textwrap
from collections.abc import Sequence
from typing import Any, TypeVar

from tandemlift import _core
from tandemlift.envs import _keywords
from tandemlift.envs._batch import SCALAR_INFO
from tandemlift.envs.endings import END_REASONS

T = TypeVar("T", bound=type)


def table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A Markdown table with padded columns."""
    cells = [[str(c).replace("|", "\\|") for c in row] for row in [header, *rows]]
    widths = [max(len(row[j]) for row in cells) for j in range(len(header))]

    def line(row: Sequence[str]) -> str:
        return "| " + " | ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) + " |"

    rule = "| " + " | ".join("-" * w for w in widths) + " |"
    return "\n".join([line(cells[0]), rule, *(line(r) for r in cells[1:])])


def observation_table(role: str) -> str:
    """Num / Name / Meaning / Unit / Scale / Frame of every component of ``role``'s vector."""
    rows = [
        (str(i), f"`{c['name']}`", c["meaning"], c["unit"], c["scale"], c["frame"])
        for i, c in enumerate(_keywords.default_spec(role)["agents"][0]["observation"])
    ]
    return table(["Num", "Name", "Meaning", "Unit", "Scale", "Frame"], rows)


def flight_table() -> str:
    """Num / Name / Meaning / Unit / Scale / Frame of the flight components below the payload
    force, numbered from 0 after the role's own."""
    base = len(_keywords.default_spec("follower")["agents"][0]["observation"])
    below = _keywords.default_spec("follower", "ctbr")["agents"][0]["observation"]
    rows = [
        (f"+{i}", f"`{c['name']}`", c["meaning"], c["unit"], c["scale"], c["frame"])
        for i, c in enumerate(below[base:])
    ]
    return table(["Num", "Name", "Meaning", "Unit", "Scale", "Frame"], rows)


#: The parameters of the env classes that are not env keywords (Python's own).
PYTHON_PARAMETERS = {
    "num_envs": "sub-environments in the batch (an int, at least 1)",
    "n_envs": "sub-environments in the batch (an int, at least 1)",
    "role": "the UAV the agent flies, `'leader'` or `'follower'` (the registered id sets it)",
    "render_mode": "`None` or `'rgb_array'` (a 400x400 image per sub-env)",
    "worlds": "`'shared'`: the sub-envs' plants share one Rapier world per chunk of the batch "
    "(one chunk per thread), stepped once for all of them; `'per_env'`: a world per sub-env. "
    "The same results bit for bit; `'shared'` is faster",
    "render_view": "the `rgb_array` view: `'top'` (top-down, drawn with numpy) or `'3d'` "
    "(perspective, to scale, with attitudes and cable tensions: matplotlib's mplot3d)",
    "seed": "sub-env `i` is seeded `seed + i` at the first reset (seeds are u64: `seed + n_envs "
    "- 1` must be below 2**64); `None`: fresh entropy",
}


def arguments_table(cls: type) -> str:
    """Parameter / Type / Default / Description / Values of ``cls.__init__``: its own
    parameters, then every env keyword with the Rust core's default, description and values
    (names, or a range in its unit)."""
    params = inspect.signature(cls.__init__).parameters
    rows = []

    def type_of(name: str) -> str:
        p = params.get(name)
        if p is None or p.annotation is inspect.Parameter.empty:
            return "-"
        return f"`{p.annotation}`"

    for name, p in params.items():
        if name in PYTHON_PARAMETERS:
            default = "required" if p.default is inspect.Parameter.empty else f"`{p.default!r}`"
            rows.append((f"`{name}`", type_of(name), default, PYTHON_PARAMETERS[name], "-"))
    for k in _keywords.KEYWORDS:
        rows.append(
            (
                f"`{k['name']}`",
                type_of(k["name"]),
                f"`{k['default']!r}`",
                k["doc"],
                _keywords.values_of(k),
            )
        )
    return table(["Parameter", "Type", "Default", "Description", "Values"], rows)


#: How each level below the payload force enters the stack, and why its period fits.
LEVEL_MEANINGS = {
    "acceleration": "the thrust vector's acceleration a = f / m - g e3 (x, y along the UAV's "
    "payload-frame estimate, z world) and the yaw rate of the heading psi_d, into the "
    "geometric controller (eqs 53-57); read at the outer step, where the paper's cable loop "
    "sets its own, 10x faster than the attitude loop (w_n = 10 rad/s)",
    "ctbr": "collective thrust and body rates, tracked by the geometric controller's own rate "
    "law M = -k_W (W - W_c) + W x J W (time constant J / k_W = 70 ms roll and pitch); every "
    "inner period, the rate the stack's attitude loop runs at, 6x shorter than the motors' "
    "12.5 ms",
    "rotor_thrusts": "the four rotor thrusts (rotor order of env/src/rotor.rs), sent as speed "
    "commands w = sqrt(f / k) into the first-order motors (12.5 ms up, 25 ms down), nothing in "
    "between; every inner period",
}


def level_table() -> str:
    """Level / Period / Component / `replace` / `residual` of every level below the payload
    force, from ``_core.action_levels()`` (the defaults, the hummingbird's rotor limit)."""
    rows = []
    for lv in _core.action_levels():
        if lv["name"] == "payload_force":
            continue
        for i, c in enumerate(lv["components"]):
            rows.append(
                (
                    f"`{lv['name']}`" if i == 0 else "",
                    f"{number(lv['period'] * 1e3)} ms" if i == 0 else "",
                    f"`{c['name']}` [{c['unit']}]",
                    f"[{number(c['replace_low'])}, {number(c['replace_high'])}]",
                    f"+-{number(c['residual_high'])}",
                )
            )
    return table(["Level", "Period", "Component", "`replace`", "`residual`"], rows)


def _action_levels() -> str:
    meanings = "\n".join(
        textwrap.fill(f"- `{k}`: {v}.", width=96, subsequent_indent="  ")
        for k, v in LEVEL_MEANINGS.items()
    )
    return f"""\
### Action levels
`action_level` chooses where the action enters the UAV's stack. `payload_force` (the default) is
the action above. Below it the action has 4 components, each affine from [-1, 1] onto the range
below in `replace` mode; in `residual` mode it is added to the stack's own command at that level,
+-`level_residual_fraction` (0.1) times half the `replace` range. The step is `action_repeat`
control periods of the level; the rest of the stack runs as in the baseline:
{meanings}

{level_table()}

Ranges from `accel_bound`, `rate_bound`, `yaw_rate_bound` and the UAV's rotor limit
f_max = k w_max^2 (here the hummingbird's); `info["action_low"]`, `info["action_high"]` give the
env's own, in physical units. `info["baseline_action"]` is the stack's own command of the last
control period at the agent's level, in `replace` action units (zeros in `residual` mode, where
a zero action flies the baseline bit for bit); fed back as the action it flies within millimetres
of the baseline (one period late, through float32). Until the stack has its first estimate
(acceleration) or attitude sample (the others), it hovers."""


def _action_space() -> str:
    d = _keywords.DEFAULTS
    x0, x1, y0, y1 = d["leader_bounds"]
    fb, rb = d["follower_bound"], d["residual_bound"]
    residual = f"+-{rb} N per component (`residual_bound`), added to the baseline's force"
    rows = [
        (
            "leader",
            f"F_x in [{x0}, {x1}] N, F_y in [{y0}, {y1}] N, affine (`leader_bounds`)",
            residual,
        ),
        ("follower", f"F_x, F_y in [-{fb}, {fb}] N (`follower_bound`)", residual),
    ]
    return f"""\
The action space is a `Box(-1, 1, (2,), float32)` at the default `action_level='payload_force'`
(`(4,)` below it, see Action levels); actions are clipped into the box. An action
is the learned UAV's desired horizontal cable force on the payload, in its own estimate of the
payload frame (the leader: UKF 2's x^B; the follower: its axis estimate), held over the step
(`action_repeat` outer periods of 10 ms). What it means depends on `action_mode` (the ranges
are the keywords' defaults):

{table(["Role", "`action_mode='replace'`", "`action_mode='residual'`"], rows)}

{_action_levels()}

### The baseline as a policy
`tandemlift.envs.baseline_policy(env)` returns `obs -> action`; its actions are
`BaselineAction` arrays that every TandemLift env recognises and executes as "no override"
(`ForceOverride::None`), so a run with it is bit-identical to `_core.BaselineRun`. Their numbers
are the baseline's force of the last outer step mapped into action units (zeros in `residual`
mode); the force the baseline will compute at the next outer step cannot be known before it
runs, so executing those numbers as a plain array would only approximate the baseline.

### Bad actions
An action of the wrong shape raises `ValueError` (the single env takes `(d,)` only, the vector
and SB3 envs `(N, d)` only, d = 2 at `payload_force`, 4 below); of a non-floating dtype,
`TypeError`; with NaN or inf, `ValueError` (the Rust core's `InvalidArgumentError`, naming the
entry). Finite actions of any float dtype
outside the box are clipped, not refused: in their own dtype, before the cast to float32, so
`1e300` in float64 is 1, not inf. See `docs/ROBUSTNESS.md`."""


def _observation_space() -> str:
    dims = {
        r: len(_keywords.default_spec(r)["agents"][0]["observation"])
        for r in ("leader", "follower")
    }
    return f"""\
The observation space is a `Box(-L, L, ({dims["leader"]},), float32)` for the leader and
`({dims["follower"]},)` for the follower (L is the core's `obs_limit`; entries are clipped into
it), computed from that UAV's own stack only: the follower's never holds the reference, the
payload IMU or leader data. Vectors are in the UAV's own estimate of the payload frame;
non-finite entries become 0.

The vector is all zeros, `valid` included, until that UAV's estimators have their first
estimate. That is the honest value of the first observation of every episode (`reset`, and the
first observation after an autoreset): at t = 0 no outer step has run, and a UKF initialises
from the first measurements it is given at its first update, so the stack holds no estimate of
anything yet (not even of its own position); any other number would be invented, or taken from
ground truth the UAV cannot see. The first step's observation is the first with estimates
(`valid` = 1). `privileged=True` observations are ground truth and are never zero-filled.

An entry is the quantity in *Unit* divided by *Scale* (l1, l2: the leader's and the follower's
cable lengths). *Frame*: `B^` is UKF 2's payload frame (the leader's estimate), `A^` the
follower's estimate of the payload axis (y = e3 x x), `world z` the world's vertical, `-` none.
`privileged=True` keeps the layout with every estimate replaced by its ground truth. The *Name*
column is the env's `obs_names`. Both tables come from the agent spec (`_core.env_spec(role)`).

### Leader (`TandemLift/Leader-v0`)
{observation_table("leader")}

### Follower (`TandemLift/Follower-v0`)
{observation_table("follower")}

### Below `payload_force`: the flight controller's components
At `action_level` `acceleration`, `ctbr` or `rotor_thrusts` the role's vector is followed by
these, from the same UAV's flight controller (its attitude and gyro samples, its own model of
its rotor speeds: it has no rotor-speed sensor), numbered after the role's last:

{flight_table()}"""


#: What each reward term weighs, in words (its numbers come from ``_core.reward_terms()``).
REWARD_MEANINGS = {
    "reward_position": "c2's tracking error (eq 6)",
    "reward_heading": "the bar's heading error",
    "reward_force": "the follower's cable force along the bar",
    "reward_sideslip": "c2's velocity across the bar",
}


def number(x: float) -> str:
    """A number as the docs write it: at most 9 significant digits, no trailing zeros."""
    return f"{float(x):.9g}"


def span(r: Sequence[float]) -> str:
    """A ``[lo, hi]`` range as ``lo-hi``."""
    return f"{number(r[0])}-{number(r[1])}"


def _rewards() -> str:
    keys = ", ".join(f"`{k}`" for k in SCALAR_INFO)
    keys = textwrap.fill(
        "As in Gymnasium's MuJoCo environments, `info` carries every term, whichever UAV "
        f"learns, beside the time and the ground-truth errors: {keys} and `baseline_action`.",
        width=96,
    )
    terms = "\n".join(
        textwrap.fill(
            f"- *{t['key']}* `= {number(t['weight'])} exp(-({t['error']}) / "
            f"{number(t['width'] ** 2)})`: {REWARD_MEANINGS[t['key']]}, "
            f"w = {number(t['width'])} {t['unit']};",
            width=96,
            subsequent_indent="  ",
        )
        for t in _core.reward_terms()
    )
    return f"""\
Per step, in [0, 1], from ground truth at the step's end. Each term is a bell
`weight exp(-e^2 / w^2)` of one error of the task (the weights and widths are
`tasks/src/rl/reward.rs`'s):

{terms}

The leader's reward is `reward_position + reward_heading`; the follower's is
`reward_force + reward_sideslip`, with `team_reward=True` the mean of that and the leader's.
{keys}"""


def _starting_state() -> str:
    r = _core.random_ranges()
    return f"""\
`reset(seed=s)` starts a new episode: the bar level at the scenario's altitude, c2 at the start
of the leader's reference and the bar along its heading, each UAV straight above its cable end,
everything at rest with the rotors at hover speed. The seed fixes every random stream of the
episode (sensor noise, disturbances and, for `scenario='random'`, the {span(r["waypoints"])}
waypoints in a {number(2 * r["half_box"])} m box through minimum snap at a peak speed of
{span(r["speed"])} m/s, a row of the paper's disturbance table or none, the payload mass of
{span(r["payload_mass"])} kg and each cable's length of {span(r["cable_length"])} m): the same seed
gives the same episode, bit for bit. A seed is a u64, an int in [0, 2**64) (a bool, a float or
an int outside the range raises `TypeError` or `ValueError` naming it). A reset without a seed
draws the next seed of the env's own stream.

The first observation is all zeros, `valid` = 0: no stack has run its first estimator update
at t = 0, so there is no estimate to report (see Observation Space); the first step's
observation carries the stacks' first estimates. Privileged observations are ground truth from
the start."""


def end_reason_table() -> str:
    """Code / Name / Outcome / Meaning of every end reason (``_core.end_reasons()``)."""
    rows = [(str(r["code"]), f"`{r['name']}`", r["outcome"], r["meaning"]) for r in END_REASONS]
    return table(["Code", "Name", "Outcome", "Meaning"], rows)


def _episode_end() -> str:
    lim = _core.failure_limits()
    return f"""\
### Termination
The closed loop failed: a crash (a body reached the ground), a cable slack for more than
{number(lim["max_slack_time"])} s, c2 more than {number(lim["max_tracking_error"])} m off its
reference, a UAV tilted by more than {number(lim["max_tilt_deg"])} deg (the defaults; a task's
`[task.episode]` may set them), a collision (the planning scenarios `obstacles` and `popup`), a
non-finite state, or a stack hit a numerical error.

### Truncation
The scenario's end, or `max_episode_seconds` of simulated time.

### Why: `info["end_reason"]`
Every `info` (at every reset and step, in every TandemLift env) holds `end_reason`, an int: 0
while the episode runs, else the code below of why it ended, so that a learning library can
stack infos into tensors. `tandemlift.end_reason(code)` gives a code's name and
`tandemlift.END_REASONS` the table (both from `_core.end_reasons()`). The closed loop's full
message (with the time and the quantities, such as `"diverged: c2 is 5.01 m from its reference
at t = 6.12 s"`) is text, so it is not in `info`: `env.end_message` (single and parallel envs)
or `env.end_messages` (vector envs, `{{index: message}}`) give it for the last step. Code that
read the text of `info["reason"]` (present only at an episode's end) reads
`info["end_reason"] != 0` for "it ended", `tandemlift.end_reason(info["end_reason"])` for
which, and `env.end_message` for the words.

{end_reason_table()}"""


def _arguments(cls: type) -> str:
    return f"""\
The keywords of `gym.make`, `gym.make_vec` and `make_sb3_vec_env`, e.g.
`gym.make("TandemLift/Leader-v0", scenario="random", action_mode="residual")`. The defaults and
descriptions of the environment keywords come from `_core.env_keywords()`, and the Rust core
checks every value:

{arguments_table(cls)}

### Errors
An unknown keyword, or a value of the wrong Python type (`privileged="no"`, `action_repeat=True`,
`scenario=3`): `TypeError` naming the keyword. A bad value (an unknown scenario, role, mode, gain
set or disturbance, `action_repeat=0`, a non-positive `max_episode_seconds`, `num_envs=0`):
`ValueError`, precisely `_core.InvalidArgumentError`, which is also a `tandemlift.TandemLiftError`,
naming the keyword. Files that cannot be read or parsed, and anything else the Rust core refuses:
`TandemLiftError`. A Rust panic surfaces as `TandemLiftError`, never as a crash."""


def _version_history() -> str:
    return """\
* v0: the initial version. Later additions that change neither dynamics, observations nor
  rewards, so the ids stayed: the reward terms in `info`; `obs_names`; the keywords `gains`,
  `leader_bounds`, `follower_bound` and `residual_bound`; every keyword checked by the Rust core
  (a value of the wrong type, such as `privileged="no"`, is a `TypeError` instead of being
  converted); `info["end_reason"]` (a code at every step) in place of the text
  `info["reason"]` at an episode's end, whose words moved to `end_message`; envs that pickle
  as their constructor's arguments; the keyword `action_level` (default `payload_force`, the
  v0 action) and the levels below it."""


_PLACEHOLDER = re.compile(r"^([ \t]*)\{(\w+)\}[ \t]*$", re.MULTILINE)


def document(cls: T) -> T:
    """Fills the placeholder lines of ``cls.__doc__`` (``{action_space}``, ``{observation_space}``,
    ``{rewards}``, ``{starting_state}``, ``{episode_end}``, ``{arguments}``,
    ``{version_history}``), each indented as its line."""
    sections: dict[str, Any] = {
        "action_space": _action_space,
        "observation_space": _observation_space,
        "rewards": _rewards,
        "starting_state": _starting_state,
        "episode_end": _episode_end,
        "arguments": lambda: _arguments(cls),
        "version_history": _version_history,
    }

    def fill(m: re.Match[str]) -> str:
        indent, name = m.group(1), m.group(2)
        text = sections[name]()
        return "\n".join(indent + line if line else "" for line in text.splitlines())

    cls.__doc__ = _PLACEHOLDER.sub(fill, cls.__doc__ or "")
    return cls
