"""The scripts of ``train/`` as modules, for the tests that call into them in-process."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

TRAIN = Path(__file__).resolve().parents[1] / "train"


def train_module(name: str):
    """``train/<name>.py``, imported once. ``train/`` is not a package: its scripts import each
    other by file name, so the folder goes on ``sys.path``, and the module is registered in
    ``sys.modules`` before it runs (dataclasses resolve their annotations through it)."""
    if str(TRAIN) not in sys.path:
        sys.path.insert(0, str(TRAIN))
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, TRAIN / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]
