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
