"""The numbers the docs quote come from the Rust core: the env docstrings are generated from
``_core`` at import, and ``scripts/sync_docs.py`` writes the README tables (``--check`` fails on
a stale one). Changing a reward weight, a random range or a failure limit in Rust changes them
all, and a test fails where it would not."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

import tandemlift.envs._docs as docs
from tandemlift import _core
from tandemlift.envs import TandemLiftEnv

ROOT = Path(__file__).resolve().parent.parent


def load_script(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_generated_blocks_are_up_to_date():
    assert load_script("sync_docs").main(["--check"]) == 0


def test_the_env_docstring_quotes_the_cores_numbers():
    doc = TandemLiftEnv.__doc__
    for t in _core.reward_terms():
        want = f"= {docs.number(t['weight'])} exp(-({t['error']}) / {docs.number(t['width'] ** 2)})"
        assert want in doc, want
    r = _core.random_ranges()
    assert f"peak speed of\n{docs.span(r['speed'])} m/s" in doc or docs.span(r["speed"]) in doc
    lim = _core.failure_limits()
    assert f"more than {docs.number(lim['max_tracking_error'])} m off" in " ".join(doc.split())


def test_a_changed_weight_reaches_the_docstring_and_fails_the_readme_check(monkeypatch, capsys):
    terms = _core.reward_terms()
    terms[0]["weight"] = 0.75
    monkeypatch.setattr(docs._core, "reward_terms", lambda: terms)
    assert "*reward_position* `= 0.75 exp(" in docs._rewards()
    sync = load_script("sync_docs")
    monkeypatch.setattr(sync._core, "reward_terms", lambda: terms)
    assert sync.main(["--check"]) == 1
    assert "README.md: block `reward-terms`" in capsys.readouterr().err


def test_a_changed_failure_limit_fails_the_scenarios_readme_check(monkeypatch):
    sync = load_script("sync_docs")
    limits = dict(_core.failure_limits(), max_slack_time=0.75)
    monkeypatch.setattr(sync._core, "failure_limits", lambda: limits)
    assert sync.main(["--check"]) == 1


@pytest.mark.parametrize("kind", ["single", "team"])
def test_the_training_configs_env_tables_are_the_cores_keywords(kind):
    """Each trainer's ``[env]`` is generated from the core's keyword table: every keyword but
    the ``reward_*`` ones (``[reward]``'s) is a field with the core's meaning and unit, and no
    other field but the trainer's own."""
    import dataclasses

    from tandemlift.train.config import EnvConfig, RewardConfig
    from tandemlift.train.team_config import TeamEnvConfig

    table, own = {"single": (EnvConfig, {"id", "n_envs"}), "team": (TeamEnvConfig, {"n_envs"})}[
        kind
    ]
    core = {k["name"]: k for k in _core.env_keywords(kind)}
    fields = {f.name: f for f in dataclasses.fields(table)}
    assert set(fields) - own == {n for n in core if not n.startswith("reward_")}
    for name, f in fields.items():
        if name in own:
            continue
        assert f.metadata["doc"] == core[name]["doc"], name
        assert f.metadata["unit"] == core[name]["unit"], name
    rewards = {f.name for f in dataclasses.fields(RewardConfig)}
    assert {f"reward_{n}" for n in rewards} == {n for n in core if n.startswith("reward_")}
