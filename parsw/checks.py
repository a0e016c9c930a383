"""Checks of case-file values: each is a predicate with an `expected` text for the error message
(the case's readers build the messages; scenes declare their sections with these), and the
CaseError a wrong case raises."""
import math
from pathlib import Path

REQUIRED = object()


class CaseError(ValueError):
    """A case file is wrong; the message names the file, the key and what was expected."""


def case_error(path, where, msg):
    """The CaseError of case file `path` at `where` (a key, "[section] key = value"): msg."""
    return CaseError(f"{path}: {where}: {msg}")


def number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def positive(v):
    return number(v) and v > 0 and math.isfinite(v)


def nonneg(v):
    return number(v) and v >= 0 and math.isfinite(v)


def finite(v):
    return number(v) and math.isfinite(v)


def pair(v):
    return (isinstance(v, list) and len(v) == 2 and all(finite(t) for t in v))


def boolean(v):
    return isinstance(v, bool)


def point(v):
    if finite(v):
        return True
    return isinstance(v, list) and 1 <= len(v) <= 2 and all(finite(t) for t in v)


def table_list(v):
    return isinstance(v, list) and all(isinstance(t, dict) for t in v)


def choice(*options):
    def check(v):
        return isinstance(v, str) and v in options
    check.expected = " or ".join(repr(o) for o in options)
    return check


def polygon(v):
    return (isinstance(v, list) and len(v) >= 3
            and all(isinstance(p, list) and len(p) == 2 and all(finite(t) for t in p) for p in v))


polygon.expected = "a list of at least 3 [x, y] vertices"


def zone(v):
    return isinstance(v, dict) and set(v) == {"n", "polygon"} and nonneg(v["n"]) and polygon(v["polygon"])


zone.expected = "a table {n = n >= 0, polygon = [[x, y], [x, y], [x, y], ...]}"


def string(v):
    return isinstance(v, str) and v != ""


def int_in(lo, hi):
    def check(v):
        return isinstance(v, int) and not isinstance(v, bool) and lo <= v <= hi
    check.expected = f"an integer from {lo} to {hi}"
    return check


positive.expected = "a positive number"
nonneg.expected = "a number >= 0"
finite.expected = "a finite number"
boolean.expected = "true or false"
table_list.expected = "a list of tables [{type = ...}, ...]"
point.expected = "a position [x, y] (2D) or x (1D)"
pair.expected = "a list of two numbers [lo, hi]"
string.expected = "a non-empty string"


def between(lo, hi):
    def check(v):
        return number(v) and lo <= v <= hi
    check.expected = f"a number from {lo:g} to {hi:g}"
    check.to_float = True
    return check


SAFE = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.")


def safe_name(v):
    return (isinstance(v, str) and 0 < len(v) <= 64 and set(v) <= SAFE and v[0] not in ".-")


safe_name.expected = ("letters, digits, '_', '-' and '.' (not first), at most 64 characters: "
                      "it names files")


def beside_case(case_path, name):
    """A file named in a case: as given when absolute, else relative to the case file's folder
    (the DEM, the Manning map, a measured record)."""
    p = Path(name)
    return p if p.is_absolute() else Path(case_path).parent / p
