"""scripts/check_docs.py: the docs cite only paths that exist, and no issue numbers or history.

The repository itself is checked by ``scripts/test.sh`` (``python scripts/check_docs.py``); these
tests show that the checker finds what it must and lets ordinary text pass.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def docs():
    spec = importlib.util.spec_from_file_location("check_docs", ROOT / "scripts/check_docs.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["check_docs"] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def checker(docs):
    return docs.Checker(docs.tracked())


def test_the_repository_passes(docs, checker):
    assert checker.paths() == []
    assert docs.history(docs.tracked()) == []


@pytest.mark.parametrize(
    "line",
    [
        "see `tasks/src/scenarios/nowhere.rs`",
        "the gains (``baselines/src/gain.rs``)",
        "[the layers](docs/ARCHITECTURE_OLD.md#layers)",
        "every `train/configs/*.yaml`",
        "`catalog.rs` holds them",
        "`../maps/obstacles99.txt`",
    ],
)
def test_a_path_that_is_not_there_is_found(checker, line):
    assert checker.missing(line, Path("docs/ARCHITECTURE.md")), line


@pytest.mark.parametrize(
    "line",
    [
        "see `tasks/src/scenarios/mod.rs`, [the layers](docs/ARCHITECTURE.md#conventions)",
        "every `train/configs/*.toml`; `scenarios/README.md` through the link",
        "units `m/s` and `rad/s`, ids `TandemLift/Leader-v0`, `F_L/F_F`",
        "`tandemlift run figure8 --out out/figure8` writes `out/figure8/trace.csv`, `metrics.json`",
        "[Rapier](https://rapier.rs/docs/) and [a section](#layout)",
        "`gains.rs` and `../maps/obstacles38.txt`",
    ],
)
def test_a_path_that_is_there_or_no_path_passes(checker, line):
    here = Path("tasks/scenarios/README.md") if "../maps" in line else Path("README.md")
    assert checker.missing(line, here) == [], line


@pytest.mark.parametrize(
    "line",
    [
        "the co-training targets (issue 13)",
        "as Issue #7 asked",
        "fixed in #12.",
        "The first session measured 9,000 steps/s",
        "## A quieter run (later session)",
        "measured in an earlier session",
        "the check was added later",
        "see /work/shared/notes/REVIEW.md",
        "(see shared paper NOTES)",
    ],
)
def test_history_and_outside_citations_are_found(docs, line):
    assert docs.story(line), line


@pytest.mark.parametrize(
    "line",
    [
        "#[derive(Debug, Clone)]",
        "# 3. the follower's turn",
        'color="#1f77b4"',
        "dimforge/rapier#581 explains the cap",
        "seeds 0-19; issues of the cable model are discussed in docs/CABLE_LOOP.md",
        "a training session of 300k steps; Ray's session API",
        "noise was added to the gyro reading",
        '`&#39;` and `r#"raw"#`',
    ],
)
def test_ordinary_text_passes(docs, line):
    assert docs.story(line) == [], line


@pytest.mark.parametrize(
    "line",
    [
        "closed loop at 100 Hz. The issue's budget: UAV UKF <= 5 us",
        "Tolerance: relative 1e-6, as the issue asks.",
        "The baseline no longer fails seed 17, and its eta2 is 0.299",
        "the env no longer accepts `scenario=`",
        "before the last one (`attitudes_of`): 1.44x",
        "before the last cut: 1.49x",
        "after all the cuts: 1.46x; before these cuts 460.0 k",
        "The baseline is now a strong one",
        "The script now also measures the machine's ceiling",
        "the serial times there are the old path's",
        "It used to return a list; the field was renamed in the rework",
        "the limit was changed to 16",
        "previously the check ran after opening",
        "as of this commit every env reads the spec",
        "the plant's code is unchanged since",
        "we renamed the keyword",
        "what the outside review found",
        "its load average during this work",
    ],
)
def test_stale_prose_is_found(docs, line):
    assert docs.stale(line), line


@pytest.mark.parametrize(
    "line",
    [
        "the UKF's lag no longer fits inside the loop",
        "above 10 ms the motors and the stiff cables are no longer resolved",
        "where it was at 20 s is no longer its colour",
        "the point before the last is dropped if the final segment is short",
        "the state before the last step in place of the final observation",
        "the buffer is used to hold one row per sub-env",
        "From time `at` (default: now) the leader follows a new reference",
        "a run that flew and fails now is a regression",
        "the old and the new reference meet at `at` with equal derivatives",
        "issues of the cable model are discussed in the cable-loop notes",
        "since the critic is centralised, the value head is zero",
        "the seed was fixed for every trial; the gains were changed by the rule",
    ],
)
def test_plain_technical_prose_passes(docs, line):
    assert docs.stale(line) == [], line


def test_stale_prose_is_checked_in_comments_not_in_code(docs, tmp_path, monkeypatch):
    """A Rust or Python file's comments and docstrings are prose; its strings are not."""
    (tmp_path / "a.rs").write_text(
        '// The issue\'s bar is 100x.\nlet m = format!("{s} is now out of range"); // is now fine\n'
    )
    (tmp_path / "b.py").write_text(
        '"""The env is now built from the spec."""\n\nMSG = "the value is now out of range"\n'
    )
    monkeypatch.setattr(docs, "ROOT", tmp_path)
    found = docs.history([Path("a.rs"), Path("b.py")])
    assert [f.split(": ")[0] for f in found] == ["a.rs:1", "a.rs:2", "b.py:1"], found
