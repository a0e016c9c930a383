"""Time series of boundary values: a constant, inline pairs `[[t, value], ...]`, or a file of two
columns (CSV or whitespace separated, `#` comments and one non-numeric header line allowed),
linearly interpolated in time (piecewise-linear between the samples, held constant outside them).
A discharge series means its interpolant: the volume it lets in over [a, b] is the interpolant's
exact integral (the trapezoid rule on the samples), `Series.integral`.

`read_series(value, base, what)` checks and builds one; SeriesError says what is wrong, naming
`what` (the case key) and, for a file, the file and line, without echoing its content."""
from pathlib import Path

import numpy as np


class SeriesError(ValueError):
    """A time series that cannot be used."""


class Series:
    """v(t), linear between the given times; `t[0]` and `t[-1]` bound where it is defined
    (a constant is defined for all t)."""

    def __init__(self, t, v, source):
        self.t = np.asarray(t, dtype=np.float64)
        self.v = np.asarray(v, dtype=np.float64)
        self.source = source

    @property
    def constant(self):
        return self.t.size == 1

    @property
    def start(self):
        return -np.inf if self.constant else float(self.t[0])

    @property
    def end(self):
        return np.inf if self.constant else float(self.t[-1])

    def __call__(self, t):
        if self.constant:
            return float(self.v[0])
        return float(np.interp(t, self.t, self.v))

    def integral(self, a, b):
        """The exact integral of the interpolant over [a, b] (a <= b): trapezoids between the
        samples inside, the end values held constant outside them (as __call__ reads it)."""
        a, b = float(a), float(b)
        if b <= a:
            return 0.0
        if self.constant:
            return float(self.v[0]) * (b - a)
        inner = self.t[(self.t > a) & (self.t < b)]
        knots = np.concatenate([[a], inner, [b]])
        vals = np.interp(knots, self.t, self.v)
        return float(np.sum(0.5 * (vals[1:] + vals[:-1]) * np.diff(knots)))


def _number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _pairs(rows, what, where):
    """Series from (t, v) rows: finite, at least two, times strictly increasing."""
    a = np.asarray(rows, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 2 or a.shape[0] < 2:
        raise SeriesError(f"{what}: {where}expected at least two [t, value] pairs")
    bad = np.flatnonzero(~np.isfinite(a).all(axis=1))
    if bad.size:
        raise SeriesError(f"{what}: {where}row {int(bad[0]) + 1} is not finite; expected finite "
                          "times and values")
    down = np.flatnonzero(np.diff(a[:, 0]) <= 0.0)
    if down.size:
        raise SeriesError(f"{what}: {where}time at row {int(down[0]) + 2} does not increase; "
                          "expected strictly increasing times")
    return a


def _read_file(path, what):
    """(t, v) rows of a two-column text file."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as e:
        raise SeriesError(f"{what}: cannot read {path} ({e.strerror or type(e).__name__})") from None
    rows = []
    header_seen = False
    for k, line in enumerate(text.splitlines(), start=1):
        s = line.split("#", 1)[0].replace(",", " ").replace(";", " ").split()
        if not s:
            continue
        try:
            vals = [float(x) for x in s]
        except ValueError:
            if not rows and not header_seen:      # one header line before the numbers
                header_seen = True
                continue
            raise SeriesError(f"{what}: {path} line {k}: expected two numbers (time, value)") \
                from None
        if len(vals) != 2:
            raise SeriesError(f"{what}: {path} line {k}: expected two columns (time, value), "
                              f"found {len(vals)}")
        rows.append(vals)
    return _pairs(rows, what, f"{path} ")


def read_series(value, base=".", what="series"):
    """A Series from a case value: a number (constant), [[t, v], ...], or a file name relative
    to `base` (the case file's folder)."""
    if _number(value):
        if not np.isfinite(value):
            raise SeriesError(f"{what} = {value!r}: expected a finite number")
        return Series([0.0], [float(value)], "constant")
    if isinstance(value, str):
        path = Path(value) if Path(value).is_absolute() else Path(base) / value
        if not path.is_file():
            raise SeriesError(f"{what} = {value!r}: no such file {path}")
        a = _read_file(path, what)
        return Series(a[:, 0], a[:, 1], str(path))
    if isinstance(value, list) and all(isinstance(r, list) and len(r) == 2
                                       and all(_number(x) for x in r) for r in value):
        a = _pairs(value, what, "")
        return Series(a[:, 0], a[:, 1], "inline")
    raise SeriesError(f"{what}: expected a number, [[t, value], ...] pairs or a file name")


def check_covers(series, t_end, what):
    """Raise SeriesError unless the series is defined over the whole run [0, t_end]."""
    if series.start > 0.0 or series.end < t_end:
        raise SeriesError(f"{what}: the series covers t = [{series.start:g}, {series.end:g}] s, "
                          f"not the run [0, {t_end:g}] s; expected a series over the whole run")
