"""``index.html``: a self-contained report (inline CSS, images as base64 PNG, no scripts)."""

from __future__ import annotations

import base64
import html

from .images import model_slug
from .markdown import (
    MODEL_COLUMNS,
    bake_notes,
    cheapest_text,
    metric_columns,
    metrics_rows,
    model_rows,
    prediction_columns,
    prediction_rows,
    recommended_text,
    summarise,
    treatment_sections,
    treatment_table,
)

__all__ = ["render_html"]

_CSS = """
body{font-family:system-ui,sans-serif;margin:1.5em auto;max-width:1300px;color:#222}
h1{font-size:1.4em}h2{font-size:1.15em;margin-top:1.6em}
table{border-collapse:collapse;font-size:.85em}td,th{border:1px solid #bbb;padding:3px 7px}
th{background:#eee}td{text-align:right}tr.rec td{background:#e3f4e3;font-weight:600}
.row{display:flex;flex-wrap:wrap;gap:10px;align-items:flex-start}
figure{margin:0}figcaption{font-size:.8em;color:#555;max-width:300px}img{max-width:100%}
img.px{width:256px;image-rendering:pixelated}
.rec-box{padding:.6em 1em;background:#eef6ee;border-left:4px solid #3a3;margin:1em 0}
code{background:#f3f3f3;padding:0 3px}
"""


def _error_images(images: dict, prefix: str, name, what: str) -> list[str]:
    """The signed and relative error maps of one prediction (roles
    ``{prefix}{kind}/{ref}/{name}``) against each reference that has them, as ``<img>``."""
    roles = [(f"{prefix}{kind}/{ref}/{name}", f"{kind} error vs {ref}, {what}")
             for ref in ("unshadowed", "shadowed") for kind in ("signed", "relative")]
    return [_img(images[role], alt) for role, alt in roles if role in images]


def _img(png: bytes, alt: str, caption: str | None = None, *, pixels: bool = False) -> str:
    data = base64.b64encode(png).decode("ascii")
    cls = ' class="px"' if pixels else ""
    tag = f'<img{cls} src="data:image/png;base64,{data}" alt="{html.escape(alt)}">'
    if caption is None:
        return f"<figure>{tag}</figure>"
    return f"<figure>{tag}<figcaption>{html.escape(caption)}</figcaption></figure>"


def _bold_answer(text: str) -> str:
    """'Recommended order: <b>order 2</b>' from :func:`recommended_text` (escaped)."""
    head, _, answer = text.partition(": ")
    return f"{html.escape(head)}: <b>{html.escape(answer)}</b>"


def render_html(doc: dict, images: dict) -> str:
    """The text of ``index.html``.

    Parameters
    ----------
    doc
        The ``metrics.json`` document.
    images
        PNG bytes by role: ``envmap``, ``reference_shadowed``, ``reference_unshadowed``,
        ``plot``, ``storage``, and per order L ``sh/L``, ``signed/unshadowed/L``,
        ``relative/unshadowed/L`` (and ``…/shadowed/L`` when the scene shadows itself);
        per lighting model ``model/SLUG``, ``model_signed/REF/SLUG`` and
        ``model_relative/REF/SLUG`` (:func:`~shref.report.images.model_images`).
    """
    e = html.escape
    rec = doc["recommendation"]
    title = f"shref accuracy report: {doc['envmap']['name']} on {doc['scene']['name']}"
    head = "".join(f"<th>{e(t)}</th>" for t in ["order"] + [t for t, _ in metric_columns(doc)])
    body_rows = []
    for row in metrics_rows(doc):
        cls = ' class="rec"' if rec["order"] is not None and row[0] == str(rec["order"]) else ""
        body_rows.append(f"<tr{cls}>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>")
    phead = "".join(f"<th>{e(t)}</th>" for t in ["prediction"]
                    + [t for t, _ in prediction_columns(doc)])
    treatment_html = []
    for ref, title in treatment_sections(doc):
        thead, trows = treatment_table(doc, ref)
        treatment_html.append(
            f"<h2>{e(title)}</h2><table><thead><tr>"
            + "".join(f"<th>{e(t)}</th>" for t in thead) + "</tr></thead><tbody>"
            + "".join("<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>"
                      for row in trows) + "</tbody></table>")
    extra_refs = [_img(images[role], alt, alt, pixels=True) for role, alt in (
        ("reference_gi", "reference, gi (interreflections; what users see with GI)"),
        ("ambient_occlusion", "ambient occlusion (cosine-weighted visibility)"))
        if role in images]
    prows = "".join("<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>"
                    for row in prediction_rows(doc))
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{e(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{e(title)}</h1>",
        f"<p>{e(summarise(doc))}</p>",
        f'<div class="rec-box">{_bold_answer(recommended_text(doc))} — metric '
        f"<code>{e(rec['metric'])}</code> against the {e(rec['reference'])} reference, "
        f"tolerance {rec['tolerance']:g}."
        + (f" Decisions judge against {e(rec['reason'])}." if rec.get("reason") else "")
        + "<br>Cheapest representation within tolerance (SH orders, lighting models and "
        f"occlusion treatments, by floats per probe and per vertex): "
        f"<b>{e(cheapest_text(doc))}</b></div>",
        "<h2>Environment map and reference</h2><div class=\"row\">",
        _img(images["envmap"], "environment map", f"environment map ({doc['envmap']['source']})"),
        _img(images["reference_unshadowed"], "reference, unshadowed",
             "reference, unshadowed (average of two seeds)", pixels=True),
        _img(images["reference_shadowed"], "reference, shadowed",
             "reference, shadowed (what users see)", pixels=True),
        *extra_refs,
        "</div>",
        "<h2>Error versus order</h2>",
        _img(images["plot"], "error versus order"),
        "<h2>Error versus storage</h2>",
        _img(images["storage"], "error versus storage",
             "noise-corrected relative RMSE against floats per probe, every prediction; "
             "ringed: the Pareto front"),
        "<h2>Metrics</h2>",
        f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body_rows)}</tbody></table>",
        *treatment_html,
        *[f"<p>{e(note)}</p>" for note in bake_notes(doc)],
        "<p>Plain metrics compare with the average of the two reference seeds and include its "
        "noise; noise-corrected metrics remove it (see docs/report.md for every definition). "
        "Quantity E/π, Mitsuba world frame, linear Rec.709.</p>",
        "<h2>Every prediction</h2>",
        f"<table><thead><tr>{phead}</tr></thead><tbody>{prows}</tbody></table>",
    ]
    if doc.get("per_model"):
        mhead = "".join(f"<th>{e(t)}</th>" for t in ["lighting model"]
                        + [t for t, _ in MODEL_COLUMNS])
        mrows = "".join("<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>"
                        for row in model_rows(doc))
        parts += ["<h2>Lighting models</h2>",
                  f"<table><thead><tr>{mhead}</tr></thead><tbody>{mrows}</tbody></table>",
                  "<p>Each model is fitted from exact integrals of the map Mitsuba renders and "
                  "imaged over the reference's own samples (docs/models.md).</p>"]
        for entry in sorted(doc["per_model"].values(), key=lambda x: (x["floats"], x["spec"])):
            slug = model_slug(entry["spec"])
            parts.append(f"<h3>{e(entry['label'])} <code>{e(entry['spec'])}</code>, "
                         f"{entry['floats']} floats</h3><div class=\"row\">")
            parts.append(_img(images[f"model/{slug}"], entry["label"],
                              f"{entry['label']}: reconstruction", pixels=True))
            parts += _error_images(images, "model_", slug, entry["spec"])
            parts.append("</div>")
    parts.append("<h2>SH reconstructions and error maps</h2>")
    for L in doc["orders"]:
        parts.append(f"<h3>Order {L}</h3><div class=\"row\">")
        parts.append(_img(images[f"sh/{L}"], f"SH order {L}", f"SH reconstruction, order {L}",
                          pixels=True))
        parts += _error_images(images, "", L, f"order {L}")
        parts.append("</div>")
    parts.append("</body></html>\n")
    return "\n".join(parts)
