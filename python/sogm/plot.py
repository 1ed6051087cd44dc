"""Pictures of scenes, grids, supercells, paths and decoding results (matplotlib).

Install with ``pip install sogm[plot]``. Every function draws into an existing ``ax``
when given one (a new figure otherwise) and returns the matplotlib objects it made, as
seaborn and scikit-image do, so that a notebook can restyle or save them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from . import _checks, _core
from .errors import InvalidArgumentError

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes

__all__ = [
    "boxplots",
    "grid_layer",
    "grid_layers",
    "path_profile",
    "scene",
    "supercell_boundaries",
    "trajectory",
]

#: Colours of the paper's classes (and of further classes, cycled).
CLASS_COLOURS = ("#6b8e23", "#8b5a2b", "#d62728", "#1f77b4", "#9467bd", "#ff7f0e")


def _plt() -> Any:
    try:
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("sogm.plot needs matplotlib: pip install 'sogm[plot]'") from exc
    return plt


def _axes(ax: Axes | None) -> Axes:
    if ax is not None:
        return ax
    _, new = _plt().subplots()
    return new  # type: ignore[no-any-return]


def _check_ax(ax: Any) -> None:
    """``ax`` is None or a matplotlib ``Axes``."""
    _plt()  # without matplotlib: the ImportError that says how to install it
    from matplotlib.axes import Axes

    if ax is not None:
        _checks.instance(ax, Axes, "ax", "None or a matplotlib Axes")


def _check_grid(grid: Any) -> None:
    _checks.instance(grid, _core.SemanticGrid, "grid", "a sogm.SemanticGrid")


def _layer_index(grid: _core.SemanticGrid, layer: Any) -> int:
    """The index of ``layer``, a layer's name or index (``UnknownLayerError`` for a name
    the grid lacks)."""
    if isinstance(layer, str):
        return int(grid.layer_index(layer))
    return _checks.integer(layer, "layer", 0, len(grid.layers))


def _colour(value: Any, name: str) -> None:
    _plt()
    from matplotlib.colors import is_color_like

    if isinstance(value, np.ndarray) or not is_color_like(value):
        raise InvalidArgumentError(f"{name}: expected a matplotlib colour, got {value!r:.80}")


def _colormap(value: Any) -> Any:
    if not isinstance(value, str):
        from matplotlib.colors import Colormap

        _checks.instance(value, (str, Colormap), "cmap", "a colormap or its name")
    try:
        return _plt().get_cmap(value)
    except ValueError as exc:
        raise InvalidArgumentError(f"cmap: {value!r:.80} is not a known colormap") from exc


def _real_array(
    value: Any, name: str, shape: tuple[int | None, ...], what: str
) -> npt.NDArray[np.float64]:
    """Real numbers of ``shape`` (``None``: any length)."""
    arr = _checks.reals(value, name)
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        raise InvalidArgumentError(f"{name}: expected shape {what}, got {arr.shape}")
    return arr


def _class_indices(value: Any, name: str, t: int, n_classes: int) -> npt.NDArray[np.int64]:
    """``t`` class indices in ``[0, n_classes)``."""
    try:  # a string, a ragged list or a list holding a bool is no list of indices
        refused = isinstance(value, (str, bytes)) or _checks._holds_bool(value)
        arr = np.asarray(None) if refused else np.asarray(value)
    except ValueError:
        arr = np.asarray(None)
    if arr.dtype.kind not in "iu" or arr.shape != (t,):
        raise InvalidArgumentError(
            f"{name}: expected {t} integer class indices, one per point of path, got {value!r:.80}"
        )
    if t and (arr.min() < 0 or arr.max() >= n_classes):
        raise InvalidArgumentError(
            f"{name}: expected class indices in [0, {n_classes}), got {arr.min()}..{arr.max()}"
        )
    return arr.astype(np.int64)


def _extent(grid: _core.SemanticGrid) -> tuple[float, float, float, float]:
    ox, oy = grid.origin
    return (ox, ox + grid.width * grid.resolution, oy, oy + grid.height * grid.resolution)


def grid_layer(
    grid: _core.SemanticGrid,
    layer: str | int,
    *,
    ax: Axes | None = None,
    values: str = "probability",
    cmap: str = "viridis",
    colorbar: bool = True,
    unobserved: str | None = "lightgrey",
) -> dict[str, Any]:
    """One layer of a grid in world coordinates, with a colour bar.

    Parameters
    ----------
    grid : SemanticGrid
    layer : str or int
    ax : matplotlib Axes, optional
    values : {"probability", "log_odds"}, default "probability"
    cmap : str, default "viridis"
    colorbar : bool, default True
    unobserved : colour or None, default "lightgrey"
        Colour of never-observed cells (None: draw their value).

    Returns
    -------
    dict
        ``{"ax", "image", "colorbar"}``.
    """
    _check_grid(grid)
    k = _layer_index(grid, layer)
    _check_ax(ax)
    _checks.choice(values, "values", ("probability", "log_odds"))
    cm = _colormap(cmap)
    _checks.flag(colorbar, "colorbar")
    if unobserved is not None:
        _colour(unobserved, "unobserved")
        cm = cm.with_extremes(bad=unobserved)
    data = grid.probabilities()[..., k] if values == "probability" else grid.log_odds[..., k]
    data = np.ma.masked_array(data, mask=~grid.observed) if unobserved is not None else data
    ax = _axes(ax)
    lim = (
        (0.0, 1.0)
        if values == "probability"
        else (float(grid.clamp[k, 0]), float(grid.clamp[k, 1]))
    )
    image = ax.imshow(data, origin="lower", extent=_extent(grid), cmap=cm, vmin=lim[0], vmax=lim[1])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{grid.layers[k]}")
    bar = ax.figure.colorbar(image, ax=ax, label=values.replace("_", "-")) if colorbar else None
    return {"ax": ax, "image": image, "colorbar": bar}


def grid_layers(grid: _core.SemanticGrid, **kwargs: Any) -> dict[str, Any]:
    """Every layer of a grid side by side, one panel each.

    Parameters
    ----------
    grid : SemanticGrid
        The map.
    **kwargs
        Passed to :func:`grid_layer` for every panel (for example ``cmap``).

    Returns
    -------
    dict
        ``{"figure", "axes", "images"}``.
    """
    _check_grid(grid)
    plt = _plt()
    n = len(grid.layers)
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 3.6), squeeze=False)
    images = [grid_layer(grid, k, ax=axes[0, k], **kwargs)["image"] for k in range(n)]
    fig.tight_layout()
    return {"figure": fig, "axes": list(axes[0]), "images": images}


def supercell_boundaries(
    grid: _core.SemanticGrid,
    labels: npt.ArrayLike,
    layer: str | int = 0,
    *,
    ax: Axes | None = None,
    color: str = "white",
    **kwargs: Any,
) -> dict[str, Any]:
    """Supercell boundaries drawn over a layer.

    Parameters
    ----------
    grid : SemanticGrid
    labels : array_like of int, shape (H, W)
    layer : str or int, default 0
    ax : matplotlib Axes, optional
    color : str, default "white"
        Colour of the boundaries.

    Returns
    -------
    dict
        ``{"ax", "image", "boundaries"}`` (the boundary overlay image).
    """
    _check_grid(grid)
    lab = np.asarray(labels) if not isinstance(labels, (str, bytes)) else np.asarray(None)
    if lab.dtype.kind not in "iu" or lab.shape != (grid.height, grid.width):
        raise InvalidArgumentError(
            f"labels: expected integer labels of shape ({grid.height}, {grid.width}), "
            f"got {labels!r:.80}"
        )
    _colour(color, "color")
    out = grid_layer(grid, layer, ax=ax, **kwargs)
    edge = np.zeros(lab.shape, bool)
    edge[:, 1:] |= lab[:, 1:] != lab[:, :-1]
    edge[1:, :] |= lab[1:, :] != lab[:-1, :]
    from matplotlib.colors import to_rgba

    overlay = np.zeros((*lab.shape, 4))
    overlay[edge] = to_rgba(color)
    boundaries = out["ax"].imshow(
        overlay, origin="lower", extent=_extent(grid), interpolation="nearest"
    )
    return {"ax": out["ax"], "image": out["image"], "boundaries": boundaries}


def trajectory(
    grid: _core.SemanticGrid,
    path: npt.ArrayLike,
    true_classes: npt.ArrayLike | None = None,
    decoded_classes: npt.ArrayLike | None = None,
    *,
    classes: Sequence[str] = ("ground", "table", "object"),
    layer: str | int = 0,
    ax: Axes | None = None,
) -> dict[str, Any]:
    """A trajectory over a map layer, its steps coloured by true and decoded class.

    Parameters
    ----------
    grid : SemanticGrid
    path : array_like, shape (T, 2)
        World points of the steps.
    true_classes, decoded_classes : array_like of int, shape (T,), optional
        Drawn as a line of dots (true) and rings around them (decoded).
    classes : sequence of str
    layer : str or int, default 0
    ax : matplotlib Axes, optional

    Returns
    -------
    dict
        ``{"ax", "image", "line", "true", "decoded"}``.
    """
    _check_grid(grid)
    pts = _real_array(path, "path", (None, 2), "(T, 2)")
    names = _checks.names(classes, "classes")
    t = d = None
    if true_classes is not None:
        t = _class_indices(true_classes, "true_classes", len(pts), len(names))
    if decoded_classes is not None:
        d = _class_indices(decoded_classes, "decoded_classes", len(pts), len(names))
    out = grid_layer(grid, layer, ax=ax, colorbar=False, cmap="Greys")
    ax = out["ax"]
    (line,) = ax.plot(pts[:, 0], pts[:, 1], "-", color="black", lw=1, label="path")
    colours = np.array(CLASS_COLOURS * (len(names) // len(CLASS_COLOURS) + 1))
    true_art = decoded_art = None
    if t is not None:
        true_art = ax.scatter(
            pts[:, 0], pts[:, 1], c=colours[t], s=12, label="true class", zorder=3
        )
    if d is not None:
        decoded_art = ax.scatter(
            pts[:, 0],
            pts[:, 1],
            facecolors="none",
            edgecolors=colours[d].tolist(),
            s=60,
            lw=1.2,
            label="decoded class",
            zorder=4,
        )
    ax.legend(loc="upper right", fontsize="small")
    return {"ax": ax, "image": out["image"], "line": line, "true": true_art, "decoded": decoded_art}


def _footprint(obj: Mapping[str, Any]) -> npt.NDArray[np.float64]:
    """The corners of a box's or book's footprint, ``(4, 2)``, turned by its yaw."""
    (cx, cy), (sx, sy), yaw = obj["center"], obj["size"][:2], obj["yaw"]
    local = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * [0.5 * sx, 0.5 * sy]
    c, s = np.cos(yaw), np.sin(yaw)
    return np.asarray(local @ np.array([[c, s], [-s, c]]) + [cx, cy], dtype=float)


def scene(
    scene: _core.Scene,
    poses: npt.ArrayLike | None = None,
    *,
    classes: Sequence[str] = ("ground", "table", "object"),
    ax: Axes | None = None,
) -> dict[str, Any]:
    """A scene from above: the floor, the table top and its legs, every object in its
    class colour, and optionally the robot's path over it.

    Parameters
    ----------
    scene : sogm.sim.Scene
    poses : array_like of float, shape (T, 2) or (T, 3), optional
        Robot poses ``(x, y[, yaw])`` in world metres, for example the ``poses`` a mapping
        run returns, drawn as a line from a ring (start) to a cross (end).
    classes : sequence of str
        Legend names of classes 0 (floor), 1 (table) and 2 (objects).
    ax : matplotlib Axes, optional

    Returns
    -------
    dict
        ``{"ax", "floor", "table", "legs", "objects", "poses"}``: the patches (one per
        leg and per object, in the scene's order) and the path's line (``None``
        without poses).
    """
    _checks.instance(scene, _core.Scene, "scene", "a sogm.sim.Scene")
    path = None
    if poses is not None:
        path = _checks.reals(poses, "poses")
        if path.ndim != 2 or path.shape[1] not in (2, 3) or len(path) == 0:
            raise InvalidArgumentError(
                f"poses: expected shape (T, 2) or (T, 3) with T >= 1, got {path.shape}"
            )
    classes = _checks.names(classes, "classes", n=3)
    _check_ax(ax)
    from matplotlib.patches import Circle, Polygon, Rectangle

    ax = _axes(ax)
    t = scene.table
    (cx, cy), (fx, fy), (tx, ty) = t["center"], scene.floor, t["size"]
    floor = Rectangle(
        (cx - fx / 2, cy - fy / 2),
        fx,
        fy,
        facecolor=CLASS_COLOURS[0],
        alpha=0.35,
        edgecolor="black" if scene.walls else "none",
        lw=3 if scene.walls else 0,
        label=f"{classes[0]}" + (" (walls)" if scene.walls else ""),
    )
    table = Rectangle(
        (cx - tx / 2, cy - ty / 2),
        tx,
        ty,
        facecolor=CLASS_COLOURS[1],
        alpha=0.6,
        edgecolor="black",
        lw=0.8,
        label=classes[1],
    )
    ax.add_patch(floor)
    ax.add_patch(table)
    legs = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            # 4 cm square, 5 cm in from the edges (under the top: drawn dashed).
            lx, ly = cx + sx * (tx / 2 - 0.07), cy + sy * (ty / 2 - 0.07)
            leg = Rectangle(
                (lx - 0.02, ly - 0.02), 0.04, 0.04, fill=False, ls="--", lw=0.6, color="black"
            )
            ax.add_patch(leg)
            legs.append(leg)
    objects = []
    for i, o in enumerate(scene.objects):
        style = {"facecolor": CLASS_COLOURS[2], "edgecolor": "black", "lw": 0.6}
        if i == 0:
            style["label"] = classes[2]
        if o["kind"] == "mug":
            patch: Any = Circle(tuple(o["center"]), o["radius"], **style)
        else:
            patch = Polygon(_footprint(o), closed=True, **style)
        ax.add_patch(patch)
        objects.append(patch)
    line = None
    if path is not None:
        (line,) = ax.plot(path[:, 0], path[:, 1], "-", color="#1f77b4", lw=0.8, label="robot")
        ax.plot(path[0, 0], path[0, 1], "o", mfc="none", color="#1f77b4")
        ax.plot(path[-1, 0], path[-1, 1], "x", color="#1f77b4")
    ax.set_xlim(cx - fx / 2 - 0.05, cx + fx / 2 + 0.05)
    ax.set_ylim(cy - fy / 2 - 0.05, cy + fy / 2 + 0.05)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper right", fontsize="small")
    return {
        "ax": ax,
        "floor": floor,
        "table": table,
        "legs": legs,
        "objects": objects,
        "poses": line,
    }


def path_profile(
    observations: npt.ArrayLike,
    class_posterior: npt.ArrayLike | None = None,
    *,
    layers: Sequence[str] = ("anomaly", "corner", "obstacle"),
    classes: Sequence[str] = ("ground", "table", "object"),
    distance: npt.ArrayLike | None = None,
    axes: Sequence[Axes] | None = None,
) -> dict[str, Any]:
    """The layer probabilities along a path and, below, the class posterior (like the
    paper's profile of the layers while approaching a mug).

    Parameters
    ----------
    observations : array_like, shape (T, N)
        Probabilities of the layers at each step.
    class_posterior : array_like, shape (T, C), optional
    layers, classes : sequence of str
    distance : array_like, shape (T,), optional
        Distance along the path (default: the step index).
    axes : two matplotlib Axes, optional

    Returns
    -------
    dict
        ``{"figure", "axes", "layer_lines", "posterior"}``.
    """
    layers = _checks.names(layers, "layers")
    classes = _checks.names(classes, "classes")
    what = f"(T, {len(layers)}), one column per name in layers"
    obs = _real_array(observations, "observations", (None, len(layers)), what)
    t = len(obs)
    post = None
    if class_posterior is not None:
        what = (
            f"({t}, {len(classes)}): a row per step of observations, a column per name in classes"
        )
        post = _real_array(class_posterior, "class_posterior", (t, len(classes)), what)
    if distance is not None:
        what = f"({t},), one per step of observations"
    x = np.arange(t) if distance is None else _real_array(distance, "distance", (t,), what)
    if axes is not None:
        _plt()
        from matplotlib.axes import Axes

        n = 2 if post is not None else 1
        one_d = isinstance(axes, Sequence) or (isinstance(axes, np.ndarray) and axes.ndim == 1)
        given = list(axes) if one_d else []
        if len(given) < n or not all(isinstance(a, Axes) for a in given):
            raise InvalidArgumentError(
                f"axes: expected a sequence of {n} matplotlib Axes, got {axes!r:.80}"
            )
        axes = given
    plt = _plt()
    if axes is None:
        n = 2 if class_posterior is not None else 1
        fig, ax_arr = plt.subplots(n, 1, sharex=True, figsize=(7, 2.6 * n), squeeze=False)
        axes = list(ax_arr[:, 0])
    fig = axes[0].figure
    layer_lines = [axes[0].plot(x, obs[:, k], label=name)[0] for k, name in enumerate(layers)]
    axes[0].set_ylim(0, 1)
    axes[0].set_ylabel("probability")
    axes[0].legend(loc="upper left", fontsize="small")
    posterior = None
    if post is not None:
        colours = [CLASS_COLOURS[i % len(CLASS_COLOURS)] for i in range(len(classes))]
        posterior = axes[1].stackplot(x, post.T, labels=list(classes), colors=colours)
        axes[1].set_ylim(0, 1)
        axes[1].set_ylabel("class posterior")
        axes[1].legend(loc="upper left", fontsize="small")
    axes[-1].set_xlabel("distance along the path [m]" if distance is not None else "step")
    return {"figure": fig, "axes": list(axes), "layer_lines": layer_lines, "posterior": posterior}


def boxplots(
    scores: Mapping[str, npt.ArrayLike],
    *,
    reference_lines: Mapping[str, float] | None = None,
    ax: Axes | None = None,
    ylabel: str = "macro F1",
) -> dict[str, Any]:
    """Box plots of scores per condition (the experiment's figure), with optional
    horizontal reference lines (for example the baselines' medians).

    Parameters
    ----------
    scores : mapping of str to array_like
        The scores of every condition (one box each, in the mapping's order).
    reference_lines : mapping of str to float, optional
        Horizontal lines, labelled with their keys.
    ax : matplotlib Axes, optional
        Where to draw; a new figure when omitted.
    ylabel : str, default "macro F1"

    Returns
    -------
    dict
        ``{"ax", "boxes", "lines"}``.
    """
    if not isinstance(scores, Mapping) or not scores:
        raise InvalidArgumentError(
            f"scores: expected a mapping of condition names to scores, got {scores!r:.80}"
        )
    names = _checks.names(list(scores), "scores")
    data = [_checks.reals(scores[k], f"scores[{k!r}]").ravel() for k in names]
    refs: dict[str, float] = {}
    if reference_lines is not None:
        if not isinstance(reference_lines, Mapping):
            raise InvalidArgumentError(
                f"reference_lines: expected a mapping of names to numbers, "
                f"got {reference_lines!r:.80}"
            )
        for key, value in reference_lines.items():
            if not isinstance(key, str):
                raise InvalidArgumentError(
                    f"reference_lines: expected names (strings) as keys, got {key!r:.80}"
                )
            refs[key] = _checks.number(value, f"reference_lines[{key!r}]")
    _check_ax(ax)
    _checks.instance(ylabel, str, "ylabel", "a string")
    ax = _axes(ax)
    boxes = ax.boxplot(data, tick_labels=names)
    lines = []
    for i, (name, value) in enumerate(refs.items()):
        lines.append(
            ax.axhline(
                value, ls="--", lw=1, color=CLASS_COLOURS[(i + 3) % len(CLASS_COLOURS)], label=name
            )
        )
    if lines:
        ax.legend(loc="lower right", fontsize="small")
    ax.set_ylabel(ylabel)
    ax.set_ylim(0, 1)
    return {"ax": ax, "boxes": boxes, "lines": lines}
