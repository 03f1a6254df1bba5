"""Statistics, formatting and target helpers of the benchmark (pure functions; see tests/unit/bench)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

NAN = float("nan")


def _finite(samples) -> np.ndarray:
    out = []
    for s in samples:
        try:
            v = float(s)
        except (TypeError, ValueError):
            continue
        if math.isfinite(v):
            out.append(v)
    return np.asarray(out, dtype=float)


def summarize(samples) -> dict:
    """``n, min, median, p95, max, mean`` of the finite samples (NaN figures when there are none).

    p95 is numpy's linear-interpolation percentile; with fewer than 20 samples it lies between the two largest.
    """
    x = _finite(samples)
    if x.size == 0:
        return dict(n=0, min=NAN, median=NAN, p95=NAN, max=NAN, mean=NAN)
    return dict(n=int(x.size), min=float(x.min()), median=float(np.median(x)),
                p95=float(np.percentile(x, 95)), max=float(x.max()), mean=float(x.mean()))


def ratio(num, den) -> float:
    """``num / den``, NaN when either is missing / non-finite or ``den`` is 0."""
    try:
        num, den = float(num), float(den)
    except (TypeError, ValueError):
        return NAN
    if not (math.isfinite(num) and math.isfinite(den)) or den == 0.0:
        return NAN
    return num / den


def overhead_ratio(total, solver) -> float:
    """``(total - solver) / solver``: time spent outside the solver per unit of solver time."""
    return ratio(float(total) - float(solver), solver)


def fmt_time(s) -> str:
    """Seconds as ``123 us`` / ``12.3 ms`` / ``1.23 s`` (``-`` when missing)."""
    try:
        s = float(s)
    except (TypeError, ValueError):
        return "-"
    if not math.isfinite(s):
        return "-"
    a = abs(s)
    if a < 1e-3:
        return f"{s * 1e6:.0f} us"
    if a < 1.0:
        return f"{s * 1e3:.1f} ms"
    return f"{s:.2f} s"


def fmt_ratio(r, digits: int = 2) -> str:
    try:
        r = float(r)
    except (TypeError, ValueError):
        return "-"
    return f"{r:.{digits}f}x" if math.isfinite(r) else "-"


def fmt_num(x, spec: str = ".3g") -> str:
    try:
        x = float(x)
    except (TypeError, ValueError):
        return "-"
    return format(x, spec) if math.isfinite(x) else "-"


@dataclass
class Target:
    """One target: ``measured op limit`` (op ``<=`` or ``>=``)."""
    name: str
    measured: float
    limit: float
    op: str = "<="
    unit: str = "s"          # "s": times, "x": ratios, "": plain numbers
    note: str = ""
    valid: bool = True       # False: the measurement does not count (e.g. the solves did not converge)

    @property
    def met(self) -> bool | None:
        m = float(self.measured) if self.measured is not None else NAN
        if not math.isfinite(m):
            return None
        if not self.valid:
            return False
        if self.op == "<=":
            return m <= self.limit
        if self.op == ">=":
            return m >= self.limit
        raise ValueError(f"unknown comparison {self.op!r}")

    @property
    def verdict(self) -> str:
        return {True: "met", False: "NOT met", None: "n/a"}[self.met]

    def _fmt(self, v) -> str:
        if self.unit == "s":
            return fmt_time(v)
        if self.unit == "x":
            return fmt_ratio(v)
        return fmt_num(v)

    def row(self) -> list[str]:
        return [self.name, f"{self.op} {self._fmt(self.limit)}", self._fmt(self.measured), self.verdict, self.note]

    def as_dict(self) -> dict:
        return dict(name=self.name, limit=self.limit, op=self.op, unit=self.unit, measured=self.measured,
                    met=self.met, verdict=self.verdict, note=self.note, valid=self.valid)


def render_table(headers, rows, title: str | None = None) -> str:
    """Fixed-width text table; the first column is left-aligned, the others right-aligned."""
    cells = [[str(h) for h in headers]] + [["" if c is None else str(c) for c in r] for r in rows]
    ncol = max(len(r) for r in cells)
    for r in cells:
        r.extend([""] * (ncol - len(r)))
    w = [max(len(r[j]) for r in cells) for j in range(ncol)]

    def line(r):
        return "  ".join(r[j].ljust(w[j]) if j == 0 else r[j].rjust(w[j]) for j in range(ncol)).rstrip()

    out = []
    if title:
        out.append(title)
    out.append(line(cells[0]))
    out.append("  ".join("-" * w[j] for j in range(ncol)))
    out.extend(line(r) for r in cells[1:])
    return "\n".join(out)
