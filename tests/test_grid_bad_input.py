"""Every bad input gets a clear exception, and the grid stays exactly as it was."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import sogm

MODEL = {"obstacle": (-0.4, 0.85)}


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"width": 0}, "width"),
        ({"height": -3}, "height"),
        ({"resolution": 0.0}, "resolution"),
        ({"resolution": float("nan")}, "resolution"),
        ({"origin": (float("inf"), 0.0)}, "origin"),
        ({"layers": []}, "layers"),
        ({"layers": ["a", "a"]}, "unique"),
        ({"layers": "obstacle"}, "single str"),
        ({"clamp": (1.0, 3.5)}, "clamp"),
        ({"clamp": [[-1, 1]] * 2}, "clamp"),
        # bounds a 32-bit float cannot hold: the message quotes them as given
        ({"clamp": (-1e39, 3.5)}, r"clamp: .*32-bit.*got \[-1e39, 3\.5\]"),
        ({"clamp": (-2.0, 1e-50)}, r"clamp: .*rounds to 0.*got \[-2\.0, 1e-50\]"),
        ({"clamp": [[-2.0, 3.5], [-2.0, 3.5], [-1e-46, 1.0]]}, r"1e-46.*layer \"obstacle\""),
        ({"width": 10**6, "height": 10**6}, "limit"),
    ],
)
def test_bad_construction(kwargs: dict[str, Any], match: str) -> None:
    args = {"width": 4, "height": 3, "resolution": 0.1, **kwargs}
    with pytest.raises(sogm.SogmError, match=match):
        sogm.SemanticGrid(**args)


def _calls() -> list[tuple[str, Callable[[sogm.SemanticGrid], Any], type[Exception], str]]:
    return [
        ("nan log-odds", lambda g: g.add_log_odds(1, 1, 0, float("nan")), ValueError, "finite"),
        (
            "inf log-odds",
            lambda g: g.add_log_odds([0, 1], [0, 1], 0, [0.1, np.inf]),
            ValueError,
            "finite",
        ),
        (
            "log-odds beyond a 32-bit float",
            lambda g: g.add_log_odds([0, 1], [0, 1], 0, [0.1, 1e39]),
            ValueError,
            r"value: .*32-bit float.*got 1e39 at flat index 1",
        ),
        ("unknown layer", lambda g: g.add_log_odds(1, 1, "walls", 0.5), KeyError, "walls"),
        ("layer index", lambda g: g.add_log_odds(1, 1, 7, 0.5), KeyError, "layer index 7"),
        ("layer type", lambda g: g.add_log_odds(1, 1, 1.5, 0.5), TypeError, "layer"),
        (
            "cell outside",
            lambda g: g.add_log_odds([0, 40], [0, 0], 0, 0.5),
            IndexError,
            r"\(40, 0\)",
        ),
        ("negative cell", lambda g: g.add_log_odds(-1, 0, 0, 0.5), IndexError, r"\(-1, 0\)"),
        ("float index", lambda g: g.add_log_odds(1.5, 0, 0, 0.5), TypeError, "ix"),
        ("ragged lengths", lambda g: g.add_log_odds([1, 2], [1], 0, 0.5), ValueError, "iy"),
        (
            "value length",
            lambda g: g.add_log_odds([1, 2], [1, 2], 0, [1, 2, 3]),
            ValueError,
            "value",
        ),
        (
            "nan endpoint",
            lambda g: g.integrate_scan((0, 0), [[0.5, np.nan]], [True], MODEL),
            ValueError,
            "endpoints",
        ),
        (
            "inf origin",
            lambda g: g.integrate_scan((np.inf, 0), [[0.5, 0.5]], [True], MODEL),
            ValueError,
            "origin",
        ),
        (
            "endpoint shape",
            lambda g: g.integrate_scan((0, 0), [0.5, 0.5], [True], MODEL),
            ValueError,
            r"\(n, 2\)",
        ),
        (
            "hits length",
            lambda g: g.integrate_scan((0, 0), [[0.5, 0.5]], [True, False], MODEL),
            ValueError,
            "hits",
        ),
        (
            "string endpoints",
            lambda g: g.integrate_scan((0, 0), [["a", "b"]], [True], MODEL),
            TypeError,
            "endpoints",
        ),
        (
            "complex endpoints",
            lambda g: g.integrate_scan((0, 0), np.ones((1, 2), complex), [True], MODEL),
            TypeError,
            "complex",
        ),
        (
            "models type",
            lambda g: g.integrate_scan((0, 0), [[0.5, 0.5]], [True], [(-0.4, 0.8)]),
            TypeError,
            "models",
        ),
        (
            "model value",
            lambda g: g.integrate_scan((0, 0), [[0.5, 0.5]], [True], {"obstacle": "x"}),
            TypeError,
            "models",
        ),
        (
            "nan model",
            lambda g: g.integrate_scan((0, 0), [[0.5, 0.5]], [True], {"obstacle": (np.nan, 1)}),
            ValueError,
            "pass",
        ),
        (
            "bool in a model pair",
            lambda g: g.integrate_scan((0, 0), [[0.5, 0.5]], [True], {"obstacle": (True, 0.8)}),
            TypeError,
            r"models\['obstacle'\]",
        ),
        (
            "model beyond float32",
            lambda g: g.integrate_scan((0, 0), [[0.5, 0.5]], [True], {"obstacle": (1e300, 1)}),
            ValueError,
            r"models\['obstacle'\]",
        ),
        (
            "no models",
            lambda g: g.integrate_scan((0, 0), [[0.5, 0.5]], [True], {}),
            ValueError,
            "model",
        ),
        (
            "ray point",
            lambda g: g.integrate_ray((0, 0, 0), (1, 1), True, MODEL),
            ValueError,
            "start",
        ),
        (
            "point outside",
            lambda g: g.probabilities_at([[0.0, 0.0], [50.0, 0.0]]),
            IndexError,
            "point 1",
        ),
        ("nan point", lambda g: g.probabilities_at([[np.nan, 0.0]]), ValueError, "points"),
        ("cell outside", lambda g: g.probabilities_of_cells([[0, 0], [40, 0]]), IndexError, "40"),
        ("negative cell", lambda g: g.probabilities_of_cells([[-1, 0]]), IndexError, "-1"),
        ("cells shape", lambda g: g.probabilities_of_cells([1, 2]), ValueError, "shape"),
        ("cells dtype", lambda g: g.probabilities_of_cells([[0.5, 1.0]]), TypeError, "cells"),
        (
            "fuse other geometry",
            lambda g: g.fuse(sogm.SemanticGrid(40, 30, 0.2, origin=(-1.0, -0.5))),
            ValueError,
            "geometry",
        ),
        (
            "fuse other layers",
            lambda g: g.fuse(sogm.SemanticGrid(40, 30, 0.1, origin=(-1.0, -0.5), layers=["a"])),
            ValueError,
            "layers",
        ),
        ("crop outside", lambda g: g.crop(35, 0, 10, 5), ValueError, "window"),
        ("crop empty", lambda g: g.crop(0, 0, 0, 5), ValueError, "window"),
        (
            "export raw",
            lambda g: g.save_map_server(0, "/tmp/never.yaml", mode="raw"),
            ValueError,
            "raw",
        ),
        (
            "export mode",
            lambda g: g.save_map_server(0, "/tmp/never.yaml", mode="bright"),
            ValueError,
            "mode",
        ),
        (
            "thresholds",
            lambda g: g.save_map_server(0, "/tmp/never.yaml", occupied_thresh=0.1, free_thresh=0.5),
            ValueError,
            "thresh",
        ),
    ]


@pytest.mark.parametrize(("name", "call", "exc", "match"), _calls(), ids=[c[0] for c in _calls()])
def test_bad_input_raises_and_leaves_the_grid_unchanged(
    grid: sogm.SemanticGrid,
    name: str,
    call: Callable[[sogm.SemanticGrid], Any],
    exc: type[Exception],
    match: str,
) -> None:
    grid.integrate_scan((0.0, 0.0), [[1.0, 1.0], [2.0, -0.3]], [True, False], MODEL)
    before = grid.copy()
    with pytest.raises(exc, match=match) as info:
        call(grid)
    assert isinstance(info.value, sogm.SogmError)
    assert grid == before
