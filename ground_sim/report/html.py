"""Self-contained HTML building blocks of the flight and campaign reports.

Everything a report needs is inside the one file: the style sheet is inline, plots are embedded as base64 PNG
``data:`` URIs, the mode timeline is inline SVG; no script, no link, no font or image is fetched
(``tests/unit/ground_sim/report/test_report_html.py`` parses a report and checks that no attribute or CSS
``url()`` points anywhere but a ``data:`` URI or an in-page ``#anchor``).
"""
from __future__ import annotations

import base64
import html
import json
import math
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Criterion", "esc", "fmt", "kv_table", "table", "criteria_table", "png_figure", "timeline_svg",
           "section", "page", "read_json", "manifest_section", "raw"]

_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;margin:0;color:#1d232b;
background:#f6f7f9}
header{background:#1d2b3a;color:#fff;padding:14px 24px}header h1{margin:0;font-size:20px}
header p{margin:4px 0 0;color:#c8d3df;font-size:13px}
nav{padding:6px 24px;background:#e8ecf1;font-size:13px}nav a{margin-right:14px;color:#1d4f91}
main{padding:8px 24px 40px;max-width:1400px}
section{background:#fff;border:1px solid #dde2e8;border-radius:6px;padding:10px 16px;margin:14px 0}
h2{font-size:16px;margin:6px 0 10px}
table{border-collapse:collapse;font-size:13px;margin:4px 0}td,th{border:1px solid #dde2e8;padding:3px 8px;
text-align:left;vertical-align:top}th{background:#f0f3f6}td.num{text-align:right;font-variant-numeric:tabular-nums}
.met{color:#176b2c;font-weight:600}.miss{color:#b3261e;font-weight:600}.na{color:#6b7280}
.verdict{font-size:18px;font-weight:700;padding:6px 10px;border-radius:4px;display:inline-block}
.verdict.met{background:#e3f4e8}.verdict.miss{background:#fbe4e2}
figure{margin:10px 0 18px}figure img{max-width:100%;border:1px solid #e4e7eb}
figcaption{font-size:12px;color:#4b5563}
pre{font-size:12px;background:#f3f4f6;padding:8px;overflow:auto;max-height:400px}
"""


@dataclass(frozen=True)
class Criterion:
    """One success criterion: ``value`` against ``limit`` (``value <= limit`` unless ``ok`` is given)."""
    name: str
    value: object
    limit: object
    unit: str = ""
    ok: bool | None = None        # None: decided from value <= limit (None value: not available)

    @property
    def met(self) -> bool | None:
        if self.ok is not None:
            return self.ok
        if not isinstance(self.value, (int, float)) or not isinstance(self.limit, (int, float)):
            return None
        return bool(math.isfinite(self.value) and self.value <= self.limit)


def esc(x) -> str:
    """HTML-escaped text of ``x``."""
    return html.escape(str(x), quote=True)


def fmt(v, spec: str = ".3g", unit: str = "") -> str:
    """A number formatted (``n/a`` for None / non-finite), other values as text; escaped."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return '<span class="na">n/a</span>'
    if isinstance(v, bool):
        return esc(v)
    if isinstance(v, (int, float)):
        s = format(v, spec) if isinstance(v, float) else str(v)
        return esc(f"{s} {unit}".strip())
    return esc(f"{v} {unit}".strip())


def table(rows, header=None, numeric: bool = True) -> str:
    """An HTML table of ``rows`` (sequences of cells, already HTML or plain values formatted by :func:`fmt`)."""
    out = ["<table>"]
    if header:
        out.append("<tr>" + "".join(f"<th>{esc(h)}</th>" for h in header) + "</tr>")
    for r in rows:
        cells = []
        for c in r:
            if isinstance(c, _Html):
                cells.append(f"<td>{c}</td>")
            elif isinstance(c, (int, float)) and not isinstance(c, bool) and numeric:
                cells.append(f'<td class="num">{fmt(c)}</td>')
            else:
                cells.append(f"<td>{fmt(c)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


class _Html(str):
    """A string that is already HTML (not escaped again by :func:`table`)."""


def raw(s: str) -> _Html:
    return _Html(s)


def kv_table(d: dict, prefix: str = "") -> str:
    """A two-column table of a (nested) dict, nested keys joined with dots."""
    rows = []

    def walk(x, key):
        if isinstance(x, dict) and x:
            for k, v in x.items():
                walk(v, f"{key}.{k}" if key else str(k))
        elif isinstance(x, (list, tuple)) and x and any(isinstance(v, (dict, list)) for v in x):
            rows.append((key, raw(f"<pre>{esc(json.dumps(x, indent=1, default=str))}</pre>")))
        else:
            rows.append((key, x if not isinstance(x, (list, tuple)) else ", ".join(map(str, x))))
    walk(d, prefix)
    return table(rows, ("field", "value"))


def criteria_table(criteria: list[Criterion]) -> str:
    rows = []
    for c in criteria:
        m = c.met
        verdict = raw('<span class="met">met</span>' if m else '<span class="miss">NOT met</span>' if m is False
                      else '<span class="na">n/a</span>')
        lim = c.limit if not isinstance(c.limit, (int, float)) or isinstance(c.limit, bool) else f"<= {c.limit:g}"
        val = c.value if not isinstance(c.value, float) else float(f"{c.value:.4g}")
        rows.append((c.name, raw(fmt(val, ".4g", c.unit)), raw(esc(f"{lim} {c.unit}".strip())), verdict))
    return table(rows, ("criterion", "value", "limit", "verdict"))


def png_figure(path: Path, caption: str = "") -> str:
    """``<figure>`` with the PNG at ``path`` embedded as a base64 data URI."""
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    cap = caption or Path(path).name
    return (f'<figure><img alt="{esc(Path(path).name)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{esc(cap)}</figcaption></figure>")


_MODE_FILL = {"entry": "#9ca3af", "powered_descent": "#3b82f6", "terminal": "#8b5cf6", "touchdown": "#22c55e",
              "safe": "#ef4444"}


def timeline_svg(transitions: list[dict], t_end: float | None, first_mode: str = "entry", width: int = 1000) -> str:
    """Inline SVG: one coloured bar per mode between its transitions, labelled with the mode and its start."""
    t_end = float(t_end) if t_end is not None and math.isfinite(t_end) else None
    segs, t0, mode = [], 0.0, first_mode
    for tr in transitions or ():
        segs.append((t0, float(tr["t_s"]), mode))
        t0, mode = float(tr["t_s"]), tr["to"]
    end = max(t_end if t_end is not None else t0, t0 + 1e-9)
    segs.append((t0, end, mode))
    scale = (width - 20) / max(end, 1e-9)
    parts = [f'<svg width="{width}" height="62" role="img" aria-label="mode timeline">']
    for a, b, m in segs:
        if b < a:
            continue
        x, w = 10 + a * scale, max((b - a) * scale, 1.5)
        parts.append(f'<rect x="{x:.1f}" y="8" width="{w:.1f}" height="22" fill="{_MODE_FILL.get(m, "#6b7280")}">'
                     f"<title>{esc(m)}: {a:.2f} - {b:.2f} s</title></rect>")
        parts.append(f'<text x="{x + 2:.1f}" y="45" font-size="11">{esc(m)}</text>'
                     f'<text x="{x + 2:.1f}" y="58" font-size="10" fill="#4b5563">{a:.1f} s</text>')
    parts.append("</svg>")
    return "".join(parts)


def section(sid: str, title: str, body: str) -> tuple[str, str, str]:
    return sid, title, body


def page(title: str, subtitle: str, sections: list[tuple[str, str, str]]) -> str:
    """The whole document: header, in-page navigation, the sections."""
    nav = "".join(f'<a href="#{esc(s)}">{esc(t)}</a>' for s, t, _ in sections)
    body = "\n".join(f'<section id="{esc(s)}"><h2>{esc(t)}</h2>\n{b}\n</section>' for s, t, b in sections)
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{esc(title)}</title>'
            f"<style>{_CSS}</style></head><body><header><h1>{esc(title)}</h1><p>{esc(subtitle)}</p></header>"
            f"<nav>{nav}</nav><main>\n{body}\n</main></body></html>\n")


def read_json(path: Path):
    """The JSON document at ``path``, or None if missing or unreadable."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


def manifest_section(out: Path, manifest: dict | None = None) -> tuple[str, str, str]:
    """The manifest section: ``manifest`` if given, else ``out/manifest.json``, else a note that none exists."""
    m = manifest if manifest is not None else read_json(Path(out) / "manifest.json")
    if not m:
        return section("manifest", "Manifest", "<p>No <code>manifest.json</code> in this folder.</p>")
    return section("manifest", "Manifest (how this was made)", kv_table(m))
