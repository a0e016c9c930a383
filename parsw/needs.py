"""What a scene needs: the momentum form, the kernel's shape and the redistribution a case gets
for the keys it leaves unset under [numerics] and [redistribution], chosen from what the case
contains (a bed, a front, water running up a shore or entering over dry ground), each with its
reason: `--dry-run` and the run's first lines say them. docs/physics.md ("Settings by scene")
gives the evidence behind each rule.

  momentum      a wave running up over a bed (a solitary wave's basin, a lake with a wave
                side): eta_gradient (exactly still at rest; the conical island's frontier at
                fine spacing, Monai's checks); any other lake over a bed: hybrid (eta_mean,
                exactly still at rest, with Vila's conservative form at bores and jumps:
                SWASHES' bumps and MacDonald's channels); a dam break over a bed: variational; a flat 2D bed with a front: vila
                (the 2D dam break's frontier); otherwise variational
  kernel_shape  elliptic in 2D where the cloud stretches: a dam-break front, a wave over a bed
                (shoaling, run-up, wrapping round an island: the conical island), a wave
                entering through a side (Monai's valley); circular otherwise (a river fed
                through an inflow side, sources and rain: a case that needs more says so, as
                cases/merewether.toml and cases/valley_2d.toml do)
  redistribution every 20 steps where the kernel is elliptic by the rule above (the stretched
                cloud parts behind fronts and run-up without it); off otherwise

Only keys the file left unset are chosen; a scene's own defaults (scenes/<scene>.defaults)
come first."""

REDISTRIBUTE_EVERY = 20


def _wave_side(v):
    """Whether a wave enters through a side (run-up onto a shore: Monai's valley)."""
    d = v["domain"]
    sides = [d.x_lo, d.x_hi] + ([d.y_lo, d.y_hi] if v["case"].dim == 2 else [])
    return "wave" in sides


def _stretches(v, raw):
    """(whether the particle cloud stretches, why) in this 2D case."""
    scene = v["case"].scene
    bed = bool(v["bed"].shapes or v["bed"].dem)
    if scene == "dam_break":
        return True, "a dam-break front"
    if scene == "solitary" and bed:
        return True, "a wave over a bed (shoaling and run-up)"
    if _wave_side(v):
        return True, "a wave entering through a side (run-up)"
    return False, "no dam-break front or wave running up"


def choose(v, raw):
    """[(section, key, value, why)] for the case's sections read so far (v: section -> record;
    raw: the tables as written)."""
    bed = bool(v["bed"].shapes or v["bed"].dem)
    two_d = v["case"].dim == 2
    stretch, why = _stretches(v, raw) if two_d else (False, "1D")
    scene = v["case"].scene
    if bed and (scene == "solitary" or (scene == "lake" and _wave_side(v))):
        form = ("eta_gradient", "a wave running up over a bed: still water stays exactly "
                "still (the conical island's frontier)")
    elif bed and scene != "dam_break":
        form = ("hybrid", "a bed with a still-water level: still water stays exactly still "
                "(eta_mean), bores and jumps conserve momentum (Vila's form where the sensor "
                "sees a shock)")
    elif bed:
        form = ("variational", "a front over a bed with no still water to keep: conservative")
    elif two_d and scene == "dam_break":
        form = ("vila", "a flat bed with a front: conservative, first-order consistent")
    else:
        form = ("variational", "a flat bed")
    return [("numerics", "momentum") + form,
            ("numerics", "kernel_shape", "elliptic" if stretch else "circular", why),
            ("redistribution", "every", REDISTRIBUTE_EVERY if stretch else 0, why)]


def describe(chosen):
    """One line of what was chosen and why ({"section.key": (value, why)}), or ''."""
    if not chosen:
        return ""
    label = {"numerics.momentum": "momentum {}", "numerics.kernel_shape": "{} kernel",
             "redistribution.every": "redistribution every {} steps"}
    return "chosen for this scene: " + "; ".join(
        (label[k].format(val) if not (k == "redistribution.every" and val == 0)
         else "no redistribution") + f" ({why})" for k, (val, why) in chosen.items())
