"""Case files: TOML -> a frozen Case, validated before any work starts. This is where callers
load a case: load(path), from_dict(tables, path), with_overrides(case, ["section.key=value"]),
to_toml(case); a wrong case raises CaseError naming the file, the key and what was expected.

Every key is declared in parsw/schema.py (SCHEMA) with its type, default and check; unknown
sections or keys, wrong types and impossible values are refused here, the tables whose entries
the user names are read by parsw/named_tables.py, and the checks across keys are
parsw/consistency.py's (the memory and output budgets among them: parsw/output_budget.py). The
case as TOML text and the --set overrides: parsw/case_toml.py."""
import copy
import dataclasses
import os
import stat
import tomllib
from pathlib import Path

from parsw import needs
from parsw.case_toml import merged, overrides as override_items, to_toml
from parsw.checks import REQUIRED, SAFE, CaseError, finite, nonneg, pair, point, positive
from parsw.checks import case_error as _err
from parsw.consistency import check_case
from parsw.named_tables import (derived_obstacles, read_boundary, read_friction_zones,
                                read_gauges, read_obstacles, read_sections, read_sources)
from parsw.scenes import SCENES
from parsw.schema import FREE_SECTIONS, SCENE_SECTIONS, SCHEMA, SECTION_NAMES, SECTIONS

# what callers import from here (the schema's names with the loader)
__all__ = ["Case", "CaseError", "FREE_SECTIONS", "REQUIRED", "SCENE_SECTIONS", "SCHEMA",
           "from_dict", "load", "to_toml", "with_overrides"]


class _CaseMethods:
    """A validated case: one frozen section object per table of the file (the scene sections of
    the other scenes are None), gauges {name: (x, y)}, obstacles {name: ((x, y), ...)} and
    friction_zones {name: (n, ((x, y), ...))} ([friction.zones], in the file's order)."""

    def replace(self, section, **values):
        """A copy with some keys of one section changed (checked like the file). The keys also
        join the case's own tables (`source`), as if written in the file, so that overrides made
        later (with_overrides) start from them."""
        raw = self.as_dict()
        raw[section].update(values)
        source = merged(self.source, [((section, k), v) for k, v in values.items()])
        return from_dict(raw, self.path, source=source)

    def as_dict(self):
        """The case as TOML-like tables (every key, defaults filled in)."""
        raw = {s: dataclasses.asdict(getattr(self, s)) for s in SCHEMA if getattr(self, s) is not None}
        raw["gauges"] = {k: list(v) for k, v in self.gauges.items()}
        raw["obstacles"] = {k: [list(p) for p in v] for k, v in self.obstacles.items()
                            if k not in self.derived}
        if self.sections:
            raw["sections"] = {k: v[0][0] if self.case.dim == 1 else [list(p) for p in v]
                               for k, v in self.sections.items()}
        if self.boundary:
            raw["boundary"] = {k: dict(v) for k, v in self.boundary.items()}
        if self.sources:
            raw["sources"] = {k: dict(v) for k, v in self.sources.items()}
        if self.friction_zones:
            zones = {}
            for k, (n, v) in self.friction_zones.items():
                if k in self.zone_files:          # the polygons of a file: the file's key
                    name, file = self.zone_files[k]
                    zones[name] = {"n": n, "file": file}
                else:
                    zones[k] = {"n": n, "polygon": [list(p) for p in v]}
            raw["friction"]["zones"] = zones
        return raw


Case = dataclasses.make_dataclass(
    "Case", [("path", str)] + [(name, object) for name in SCHEMA]
    + [("gauges", dict), ("obstacles", dict, dataclasses.field(default_factory=dict)),
       ("boundary", dict, dataclasses.field(default_factory=dict)),
       ("friction_zones", dict, dataclasses.field(default_factory=dict)),
       # read from files: friction zone -> (its name in the case, its file); the united building
       # footprints {name: ((x, y), ...)}; the names of the obstacles the case did not write
       # (solid buildings, NODATA walls)
       ("zone_files", dict, dataclasses.field(default_factory=dict)),
       ("footprints", dict, dataclasses.field(default_factory=dict)),
       ("derived", frozenset, dataclasses.field(default_factory=frozenset)),
       ("sections", dict, dataclasses.field(default_factory=dict)),
       ("sources", dict, dataclasses.field(default_factory=dict)),
       # the tables as the file wrote them (defaults not filled in): --set edits these and the
       # case is validated anew, so an override is the key written in the file
       ("source", object, dataclasses.field(default=None, compare=False, repr=False)),
       # the settings parsw/needs.py chose for keys the file left unset: {"section.key":
       # (value, why)}
       ("chosen", dict, dataclasses.field(default_factory=dict, compare=False, repr=False)),
       # the bed shapes the scene sets itself (scenes/<scene>.bed_shapes: Thacker's paraboloid),
       # which bathymetry.bed_of adds to [bed]'s; made from the scene's section
       ("scene_shapes", tuple, dataclasses.field(default=(), compare=False, repr=False))],
    bases=(_CaseMethods,), frozen=True)
Case.__doc__ = _CaseMethods.__doc__


def from_dict(raw, path="<case>", source=None):
    """Validate a parsed TOML table and build the Case. source: the tables the user wrote, where
    `raw` has defaults filled in (Case.replace); default `raw` itself."""
    if not isinstance(raw, dict):
        raise _err(path, "file", "expected a TOML table")
    source = copy.deepcopy(raw if source is None else source)
    for section in raw:
        if section not in SECTION_NAMES:
            raise _err(path, f"[{section}]", f"unknown section; expected one of "
                       f"{', '.join(SECTION_NAMES)}")
    zones = {}
    if isinstance(raw.get("friction"), dict) and "zones" in raw["friction"]:
        # [friction.zones] is a table inside [friction]: read apart from its keys
        zones = raw["friction"]["zones"]
        raw = {**raw, "friction": {k: v for k, v in raw["friction"].items() if k != "zones"}}
    values = {}
    scene = raw.get("case", {}).get("scene") if isinstance(raw.get("case"), dict) else None
    for section, keys in SCHEMA.items():
        if section in SCENE_SECTIONS and section != scene:
            if raw.get(section):
                raise _err(path, f"[{section}]", f"this section sets up scene {section!r}; the case's "
                           f"scene is {scene!r} (remove the section or change [case] scene)")
            values[section] = None
            continue
        table = raw.get(section, {})
        if not isinstance(table, dict):
            raise _err(path, f"[{section}]", "expected a table")
        for key in table:
            if key not in keys:
                raise _err(path, f"[{section}] {key}",
                           f"unknown key; expected one of {', '.join(keys)}")
        sec = {}
        for key, (check, default, meaning) in keys.items():
            if key in table and table[key] is not None:
                v = table[key]
                if not check(v):
                    raise _err(path, f"[{section}] {key} = {v!r}",
                               f"expected {check.expected} ({meaning})")
                sec[key] = float(v) if (check in (positive, nonneg, finite)
                                        or getattr(check, "to_float", False)) else \
                    [float(t) for t in v] if check is pair else \
                    ([float(v)] if finite(v) else [float(t) for t in v]) if check is point else v
            elif default is REQUIRED:
                raise _err(path, f"[{section}] {key}", f"missing; expected {check.expected} ({meaning})")
            else:
                sec[key] = default
        values[section] = SECTIONS[section](**sec)
    chosen = _resolve_defaults(values, raw)
    values["gauges"] = read_gauges(raw.get("gauges", {}), path, values["case"].dim)
    values["obstacles"] = read_obstacles(raw.get("obstacles", {}), path, values["case"].dim)
    values["sections"] = read_sections(raw.get("sections", {}), path, values["case"].dim)
    values["boundary"] = read_boundary(raw.get("boundary", {}), path, values)
    values["sources"] = read_sources(raw.get("sources", {}), path, values["case"].dim)
    values["friction_zones"], values["zone_files"] = read_friction_zones(zones, path,
                                                                         values["case"].dim)
    derived_obstacles(values, path)
    if values["case"].name is None:         # the file's name, made safe for a folder name
        stem = "".join(ch if ch in SAFE else "_" for ch in Path(path).stem).lstrip(".-") or "case"
        values["case"] = dataclasses.replace(values["case"], name=stem[:64])
    shapes = tuple(SCENES[values["case"].scene].bed_shapes(_Proto(values)))
    case = Case(path=str(path), source=source, chosen=chosen, scene_shapes=shapes, **values)
    check_case(case)
    return case


def _set(values, section, **keys):
    values[section] = dataclasses.replace(values[section], **keys)


def _resolve_defaults(values, raw):
    """Keys whose default depends on others: the shorthand friction.dry_depth, the scene's own
    defaults (scenes/<scene>.defaults), the dimension's."""
    fr = values["friction"]
    if fr.dry_depth is not None:
        # the shorthand sets both thresholds where the file did not set them itself
        if raw.get("particles", {}).get("wet_depth") is None:
            _set(values, "particles", wet_depth=fr.dry_depth)
        if raw.get("friction", {}).get("depth_floor") is None:
            _set(values, "friction", depth_floor=fr.dry_depth)
    d = values["domain"]
    if values["case"].dim == 2:
        _set(values, "domain", y_lo=d.y_lo or d.y_sides, y_hi=d.y_hi or d.y_sides)
    scene = SCENES[values["case"].scene]
    proto = _Proto(values)
    for key, value in scene.defaults(proto).items():
        section, name = key.split(".")
        if getattr(values[section], name) is None:
            _set(values, section, **{name: value})
    chosen = {}
    for section, name, value, why in needs.choose(values, raw):
        if getattr(values[section], name) is None:
            _set(values, section, **{name: value})
            chosen[f"{section}.{name}"] = (value, why)
    if values["particles"].hsml_max_factor is None:
        _set(values, "particles", hsml_max_factor=200.0 if values["case"].dim == 1 else 20.0)
    return chosen


class _Proto:
    """The sections read so far, as attributes (what a scene's defaults() and bed_shapes()
    read)."""

    def __init__(self, values):
        self.__dict__.update(values)


def with_overrides(case, overrides):
    """The case with `section.key=value` overrides (command line --set; a table inside a section
    as `boundary.x_lo.discharge=...`, `friction.zones.road.n=...`): each is the key written into
    the file's tables, and the case is validated once with all of them, so their order does not
    matter and a key whose effect reaches others (friction.dry_depth) acts as in the file."""
    overrides = list(overrides)
    if not overrides:
        return case
    items = override_items(overrides, SECTION_NAMES)
    source = case.source if case.source is not None else case.as_dict()
    try:
        return from_dict(merged(source, items), case.path)
    except CaseError as e:
        raise CaseError(f"{e} (with --set {' '.join(overrides)})") from None


CASE_FILE_MAX = 16 * 2**20      # bytes: a case file is a page of text; larger is not one


def _file_kind(mode):
    for test, kind in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return kind
    return "not a file"


def load(path):
    """Read and validate a case file: a regular file (a FIFO or a device such as /dev/zero is
    refused before it is opened: reading one may block or never end) of at most CASE_FILE_MAX
    bytes."""
    path = Path(path)
    try:
        st = os.stat(path)
        if not stat.S_ISREG(st.st_mode):
            raise CaseError(f"{path}: not a regular file ({_file_kind(st.st_mode)}); expected a "
                            "case file (TOML)")
        if st.st_size > CASE_FILE_MAX:
            raise CaseError(f"{path}: {st.st_size / 2**20:.3g} MB; expected a case file (TOML) of "
                            f"at most {CASE_FILE_MAX // 2**20} MB")
        # opened without blocking (a FIFO put at the name after the check), read to the limit
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                raise CaseError(f"{path}: not a regular file; expected a case file (TOML)")
            data = f.read(CASE_FILE_MAX + 1)
    except FileNotFoundError:
        raise CaseError(f"{path}: cannot read the case file (no such file)") from None
    except OSError as e:
        raise CaseError(f"{path}: cannot read the case file ({e.strerror})") from None
    if len(data) > CASE_FILE_MAX:
        raise CaseError(f"{path}: larger than {CASE_FILE_MAX // 2**20} MB; expected a case file "
                        "(TOML)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise CaseError(f"{path}: not a text file (byte {e.start} is not UTF-8); expected a case "
                        "file (TOML)") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise CaseError(f"{path}: not valid TOML: {e}") from None
    return from_dict(raw, str(path))
