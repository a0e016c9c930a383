"""A case as TOML: the effective case written back as text (to_toml, every key with the
defaults and overrides: what a run stores in its outputs and a restart reads), and the command
line's `--set section.key=value` overrides read into ((table, ..., key), value) items
(overrides) that are written into the case file's own tables (merged) before the case is
validated anew (config.with_overrides)."""
import copy
import tomllib

import numpy as np

from parsw.checks import CaseError


def toml_value(v):
    """A value as TOML writes it (a numpy scalar as a plain number)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return repr(int(v))
    if isinstance(v, (float, np.floating)):   # a plain number, also for a numpy scalar
        return repr(float(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(t) for t in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k if k.isidentifier() else toml_value(k)} = {toml_value(t)}"
                               for k, t in v.items()) + "}"
    raise TypeError(f"cannot write {v!r} as TOML")


def to_toml(case):
    """The effective case (every key, defaults and overrides included) as TOML text that
    from_dict reads back to an equal case."""
    def key(k):
        return k if k.isidentifier() else toml_value(k)

    lines = []
    for section, table in case.as_dict().items():
        items = [(k, v) for k, v in table.items() if v is not None]
        if not items:
            continue
        lines.append(f"[{section}]")
        # a table inside a section ([friction.zones]) follows the section's keys as [section.key]
        lines += [f"{key(k)} = {toml_value(v)}" for k, v in items if not isinstance(v, dict)]
        lines.append("")
        for k, sub in items:
            if isinstance(sub, dict):
                lines.append(f"[{section}.{key(k)}]")
                lines += [f"{key(name)} = {toml_value(v)}" for name, v in sub.items()]
                lines.append("")
    return "\n".join(lines)


def _value(text):
    """A --set value as TOML reads it (numbers, booleans, strings, arrays, inline tables); a bare
    word that is not TOML is taken as a string."""
    text = text.strip()
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text.strip('"')


def merged(source, items):
    """A deep copy of the tables `source` with ((table, ..., key), value) items set (tables
    made where missing)."""
    out = copy.deepcopy(source) if source is not None else {}
    for path, value in items:
        t = out
        for name in path[:-1]:
            if not isinstance(t.get(name), dict):
                t[name] = {}
            t = t[name]
        t[path[-1]] = value
    return out


def overrides(items, sections):
    """[((table, ..., key), value)] of `section.key=value` texts (a table inside a section as
    `boundary.x_lo.discharge=...`), each section one of `sections`; CaseError names a malformed
    one."""
    out = []
    for kv in items:
        if "=" not in kv or "." not in kv.split("=", 1)[0]:
            raise CaseError(f"--set {kv}: expected section.key=value (e.g. particles.spacing=5)")
        key, value = kv.split("=", 1)
        path = tuple(t.strip() for t in key.strip().split("."))
        if path[0] not in sections:
            raise CaseError(f"--set {kv}: unknown section [{path[0]}]; expected one of "
                            f"{', '.join(sections)}")
        if not all(path):
            raise CaseError(f"--set {kv}: expected section.key=value (e.g. particles.spacing=5)")
        out.append((path, _value(value)))
    return out
