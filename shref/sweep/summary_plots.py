"""Plots of a library: how much of it each prediction handles, and how its error is spread.

Both plot the *judged* metric of a :class:`~shref.sweep.summary.SettingsGroup` (for
``rel_rmse`` its upper confidence bound, as the recommender judges it), one value per
map, with matplotlib's object API (no pyplot state).

* ``handled``: the share of the library's maps whose judged value meets the tolerance,
  against the cost (floats per probe + per vertex, log axis), one line per family (a
  model, window and treatment at its several sizes; points labelled with the order) —
  "how much of our library does this representation handle at this cost?";
* ``distribution``: per family, box plots over the maps of the judged value for each of
  its predictions (cheapest first; whiskers at the 5th and 95th percentiles, every map
  beyond them a dot), on a log axis, with the tolerance.
"""

from __future__ import annotations

import io

import numpy as np

__all__ = ["group_plots", "handled_png", "distribution_png"]

_TINY = 1e-6  # log axes: zeros are drawn at this floor


def _figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=100)
    FigureCanvasAgg(fig)
    return fig


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    return buf.getvalue()


def _families(group) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for key, facts in group.predictions.items():
        out.setdefault(facts["family"] or facts["model"] or key, []).append(key)
    return out


def _plain_ticks(ax, values: list[int]) -> None:
    """Ticks at the floats measured (when few), written as plain integers."""
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    if 0 < len(values) <= 14:
        ax.set_xticks(values, [str(v) for v in values], fontsize=7)
    else:
        ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())


def handled_png(group) -> bytes:
    """PNG: share of maps meeting the tolerance vs floats per probe (module docstring)."""
    fig = _figure(7.5, 3.8)
    ax = fig.add_subplot()
    share = group.handled()
    for i, (family, keys) in enumerate(sorted(_families(group).items())):
        keys = sorted(keys, key=lambda k: group.predictions[k]["cost"])
        x = [group.predictions[k]["cost"] for k in keys]
        y = [100 * share[k] for k in keys]
        ax.plot(x, y, marker="o", ms=4, lw=1.2, color=f"C{i % 10}", label=family)
        for k, xi, yi in zip(keys, x, y, strict=True):
            order = group.predictions[k]["order"]
            if order is not None:
                ax.annotate(str(order), (xi, yi), textcoords="offset points", xytext=(0, 5),
                            ha="center", fontsize=6.5, color=f"C{i % 10}")
    ax.set_xscale("log")
    _plain_ticks(ax, sorted({f["cost"] for f in group.predictions.values() if f["cost"]}))
    ax.set_ylim(-3, 103)
    ax.set_xlabel("floats per probe (RGB) + per vertex; labels: order")
    ax.set_ylabel(f"% of {len(group.verdicts)} maps meeting")
    ax.set_title(f"{group.judged_by} <= {group.tolerance:g} against {group.reference}",
                 fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return _png(fig)


def distribution_png(group) -> bytes:
    """PNG: per family, box plots of the judged value across maps (module docstring)."""
    families = sorted(_families(group).items())
    fig = _figure(7.5, 2.4 * max(1, len(families)) + 0.4)
    axes = fig.subplots(len(families), 1, squeeze=False)[:, 0]
    for ax, (family, keys) in zip(axes, families, strict=True):
        keys = sorted(keys, key=lambda k: (group.predictions[k]["cost"], k))
        data = [np.maximum(np.fromiter(group.values[k].values(), float), _TINY) for k in keys]
        labels = [str(group.predictions[k]["order"]) if group.predictions[k]["order"]
                  is not None else group.predictions[k]["label"] for k in keys]
        ax.boxplot(data, whis=(5, 95), sym=".", widths=0.6)
        ax.set_xticks(range(1, len(keys) + 1), labels, fontsize=7)
        ax.axhline(max(group.tolerance, _TINY), color="C3", lw=1,
                   label=f"tolerance {group.tolerance:g}")
        ax.set_yscale("log")
        ax.set_ylabel(group.judged_by, fontsize=8)
        ax.set_title(f"{family}: {group.judged_by} across {len(group.verdicts)} maps "
                     f"(boxes: quartiles, whiskers: 5th-95th percentile)", fontsize=8)
        ax.grid(True, which="both", axis="y", alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("order (or model)")
    fig.tight_layout()
    return _png(fig)


def group_plots(group) -> dict[str, bytes]:
    """``{"handled": png, "distribution": png}`` for a group with measured maps, else ``{}``."""
    if not group.verdicts or not group.predictions:
        return {}
    return {"handled": handled_png(group), "distribution": distribution_png(group)}
