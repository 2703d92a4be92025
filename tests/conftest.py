"""Shared fixtures: ``smcl`` as a subprocess, one short saved session for the app tests, and a
few small helpers (an observer that ignores the steps, a stream whose concept splits)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

SMCL = [sys.executable, "-m", "app.cli"]
REPO = Path(__file__).resolve().parent.parent
SHORT_MINUTES = 0.5  # 600 steps: long enough for the change detector to announce changes


class QuietObserver:
    """A session observer that ignores the steps: subclass it for the hook a test watches."""

    def on_reset(self, session):
        pass

    def on_step(self, session, record, events):
        pass

    def on_close(self, session):
        pass


def flashing_stream() -> np.ndarray:
    """24 encounters of one pattern on sensor 2 and the wheels (8 sensors + 2 motors, l_min 40).

    From the 9th on, every other encounter also flashes sensor 0, which the concept found on the
    first (dark) encounters does not hold: with ``split=True`` the concept splits on it.
    """
    rng = np.random.default_rng(3)
    t = np.arange(160)
    rows = []
    for k in range(24):
        seg = np.zeros((160, 10))
        seg[:, 2] = np.where((t > 40) & (t < 120), 0.5 + 0.2 * np.sin(t / 6), 0.0)
        seg[:, 8] = np.where((t > 40) & (t < 120), 0.3, 0.6)
        seg[:, 9] = 0.6
        if k >= 8 and k % 2:
            seg[:, 0] = 0.5 * np.exp(-0.5 * ((t - 80) / 5.0) ** 2)
        rows.append(seg + 0.002 * rng.standard_normal(seg.shape))
    return np.vstack(rows)


def smcl_env(**extra: str) -> dict[str, str]:
    """Environment for an ``smcl`` subprocess: no display, rerun quiet, the repo importable."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env.update(CI="1", PYTHONPATH=str(REPO), **extra)
    return env


@pytest.fixture(scope="session")
def short_session(tmp_path_factory):
    """``smcl run --save`` of a short session: (recording path, its JSON summary)."""
    out = tmp_path_factory.mktemp("short")
    rrd, summary = out / "short.rrd", out / "short.json"
    done = subprocess.run([*SMCL, "run", "--seed", "0", "--minutes", str(SHORT_MINUTES),
                           "--save", str(rrd), "--json", str(summary)],
                          cwd=out, env=smcl_env(), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return rrd, json.loads(summary.read_text())
