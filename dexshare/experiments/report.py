"""``report.html``: one self-contained page (tables + matplotlib plots embedded as base64 PNGs, no external files).

:func:`joint_learning_figures` draws the two plots of a joint-learning run: success vs γ after every round,
and success per round (the collection success of each round, plus the held-out assisted / unassisted success
where evaluated). :func:`write_report` assembles tables and figures into the page.
"""

from __future__ import annotations

import base64
import html
import io
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dexshare.extras import require

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from dexshare.learn.loop import RoundResult

__all__ = ["Table", "figure_png", "joint_learning_figures", "write_report"]

Table = tuple[str, Sequence[str], Sequence[Sequence[Any]]]
"""(caption, header, rows) of one table."""

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 980px; margin: 2em auto; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; }
th, td { border: 1px solid #bbb; padding: 4px 10px; text-align: right; }
th { background: #eee; } td:first-child, th:first-child { text-align: left; }
figure { margin: 1em 0; } figcaption { color: #555; font-size: 0.9em; }
pre { background: #f6f6f6; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
"""


def _figure_module() -> Any:
    matplotlib = require("matplotlib", extra="viz")

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    return Figure


def figure_png(fig: Figure) -> str:
    """A figure as a base64-encoded PNG."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")
    return base64.b64encode(buf.getvalue()).decode("ascii")


def joint_learning_figures(rounds: Sequence[RoundResult], label: str = "") -> list[tuple[str, Figure]]:
    """(caption, figure): success vs γ per round (if evaluated), and success per round."""
    fig_cls = _figure_module()
    figs: list[tuple[str, Figure]] = []
    suffix = f" ({label})" if label else ""
    if any(r.eval for r in rounds):
        fig = fig_cls(figsize=(6, 3.6))
        ax = fig.add_subplot()
        for r in rounds:
            if r.eval:
                gs = sorted(g for g in r.eval if isinstance(g, float))
                ax.plot(gs, [r.eval[g].success_rate for g in gs], marker="o", label=f"after round {r.round}")
        ax.set_xlabel("γ (agent's share)")
        ax.set_ylabel("success rate (held-out seeds)")
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        figs.append((f"Success vs γ after each round{suffix}; γ = 0 the operator alone, γ = 1 the agent alone.", fig))
    fig = fig_cls(figsize=(6, 3.6))
    ax = fig.add_subplot()
    xs = [r.round for r in rounds]
    ax.plot(xs, [r.collection.success_rate for r in rounds], marker="o", label="collection (round's γ)")
    ax.set_xticks(xs)
    ax.set_xlabel("round (0: γ = 0)")
    ax.set_ylabel("success rate")
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    figs.append((f"Success per round of collection{suffix}.", fig))
    return figs


def _table_html(caption: str, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    def cell(v: Any) -> str:
        if v is None:
            return "–"
        if isinstance(v, float):
            return f"{v:.3g}"
        return html.escape(str(v))

    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{cell(v)}</td>" for v in row) + "</tr>" for row in rows)
    return f"<h3>{html.escape(caption)}</h3><table><tr>{head}</tr>{body}</table>"


def write_report(
    path: str | Path,
    title: str,
    *,
    intro: str = "",
    tables: Sequence[Table] = (),
    figures: Sequence[tuple[str, Figure]] = (),
    details: str | None = None,
) -> Path:
    """Write a self-contained ``report.html`` (plots inlined as base64 PNGs); return its path."""
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"]
    parts.append(f"<style>{_STYLE}</style></head><body><h1>{html.escape(title)}</h1>")
    if intro:
        parts.append(f"<p>{html.escape(intro)}</p>")
    for caption, header, rows in tables:
        parts.append(_table_html(caption, header, rows))
    for caption, fig in figures:
        png = figure_png(fig)
        parts.append(
            f"<figure><img alt='{html.escape(caption)}' src='data:image/png;base64,{png}'>"
            f"<figcaption>{html.escape(caption)}</figcaption></figure>"
        )
    if details:
        parts.append(f"<h3>Run details (JSON)</h3><pre>{html.escape(details)}</pre>")
    parts.append("</body></html>\n")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("".join(parts), encoding="utf-8")
    return out


def round_rows(rounds: Sequence[RoundResult]) -> list[list[Any]]:
    """Rows of the per-round table: round, γ, attempts, success, horizon, speed, valid episodes, training."""
    rows = []
    for r in rounds:
        c = r.collection
        train = "" if r.train is None else f"{r.train['kind']} {r.train['steps']} steps"
        rows.append(
            [r.round, r.gamma, c.episodes, c.success_rate, c.horizon, c.collection_speed, r.valid_episodes, train]
        )
    return rows


ROUND_HEADER = ("round", "γ", "attempts", "success", "horizon", "speed [ep/h]", "valid so far", "training")


def comparison_rows(assisted: Any, unassisted: Any) -> list[list[Any]]:
    """Rows assisted vs unassisted (:class:`~dexshare.learn.metrics.CollectionStats`) and their ratios."""

    def ratio(a: float | None, b: float | None) -> float | None:
        return None if a is None or b is None or b == 0 else a / b

    return [
        [
            "success rate",
            unassisted.success_rate,
            assisted.success_rate,
            assisted.success_rate - unassisted.success_rate,
        ],
        ["horizon [steps]", unassisted.horizon, assisted.horizon, ratio(assisted.horizon, unassisted.horizon)],
        [
            "collection speed [ep/h]",
            unassisted.collection_speed,
            assisted.collection_speed,
            ratio(assisted.collection_speed, unassisted.collection_speed),
        ],
    ]


COMPARISON_HEADER = ("", "unassisted (γ = 0)", "assisted", "assisted − / ÷ unassisted")
