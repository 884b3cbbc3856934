"""The obstacle-response traces (docs/figures/obstacle_response.png) and their figure."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from agents import make_agent
from roadenv.envs.config import make_config
from roadenv.evaluation.obstacle_response import (
    DEFAULT_OBSTACLES,
    obstacle_response,
    plot_obstacle_response,
)

L = 2.97  # wheelbase [m]


@pytest.fixture(scope="module")
def traces(tmp_path_factory):
    path = tmp_path_factory.mktemp("roads") / "flat.csv"
    x = 0.05 * np.arange(2001)
    np.savetxt(
        path, np.column_stack([x, 0 * x, 0 * x]), delimiter=",", header="x,z_left,z_right",
        comments="",
    )  # fmt: skip
    agents = {n: make_agent(n, make_config()) for n in ("passive", "skyhook")}
    return obstacle_response(agents, {"road_file": str(path)}, speed_kmh=36.0)


def test_one_trace_per_obstacle_and_agent(traces) -> None:
    assert [(t.obstacle, t.agent) for t in traces] == [
        (o, a) for o in DEFAULT_OBSTACLES for a in ("passive", "skyhook")
    ]
    for t in traces:
        assert t.peak_acc == np.max(np.abs(t.body_acc))
        assert t.tyre_load_loss == max(0.0, 1.0 - t.tyre_load.min())
        assert t.s[-1] > L + 10.0  # both axles past the obstacle


def test_the_flat_road_is_still_until_the_front_wheels_meet_the_obstacle(traces) -> None:
    step = 36.0 / 3.6 * 0.01  # m per control step
    for t in traces:
        side = 1 if t.spec.get("side") == "right" else 0
        moved = np.abs(t.tyre_load - 1.0) > 1e-12
        first_front = t.s[np.argmax(moved[side])]
        assert -step <= first_front <= step, (t.obstacle, first_front)
        assert np.all(t.body_acc[t.s < -step] == 0.0)
        # The rear wheel's tyre load follows the body until the rear wheel meets the
        # obstacle one wheelbase later; then it jumps by far more than before.
        rear = np.abs(t.tyre_load[side + 2] - 1.0)
        before = rear[(t.s > 0) & (t.s < L - step)].max()
        after = rear[(t.s >= L) & (t.s < L + 0.7)].max()
        assert after > 3 * before, (t.obstacle, before, after)


def test_the_figure(traces, tmp_path: Path) -> None:
    fig = plot_obstacle_response(traces)
    assert len(fig.axes) == 3 * len(DEFAULT_OBSTACLES)
    assert fig.axes[0].get_title().startswith("bump 5 cm high, 0.5 m long")
    fig.savefig(tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 10_000


def test_bad_options() -> None:
    with pytest.raises(ValueError, match="env_options must not set obstacles"):
        obstacle_response({}, {"obstacles": []})
    with pytest.raises(ValueError, match="speed_kmh must be a finite number > 0"):
        obstacle_response({}, speed_kmh=0.0)
