"""`parsw run CASE --dry-run`: what a run of the case would be, without running it: the particle
count at t = 0 (counted column by column over the ranks: no rank makes them all), the memory,
the physics the case turns on and the settings chosen for it (rank 0 prints)."""
from parsw import config
from parsw.bathymetry import dem_nodata
from parsw.checks import beside_case
from parsw.exits import fail
from parsw.io.raster import scan
from parsw.needs import describe
from parsw.output_budget import (BYTES_PER_NODE, BYTES_PER_PARTICLE, flood_bytes_per_cell,
                                 flood_cells, lattice_nodes)
from parsw.parallel.initial import line_counts, strip_axis
from parsw.scenes import EmptyScene, check_not_empty, rest_level


def command(args, comm):
    """`parsw run CASE --dry-run [--set ...]`: the case validated, then dry_run."""
    try:
        case = config.with_overrides(config.load(args.case), args.set)
    except config.CaseError as e:
        return fail(comm, str(e))
    return dry_run(case, comm)


def dry_run(case, comm):
    """What a run of `case` would be: particles, memory, physics (rank 0 prints)."""
    try:               # counted column by column over the ranks: no rank makes them all
        columns, rows = line_counts(case, comm)
        n = int(columns[0].sum())
        check_not_empty(case, n)
        axis = strip_axis(case, columns, rows)
    except EmptyScene as e:
        return fail(comm, str(e))
    if comm.Get_rank() != 0:
        return 0
    nodes = lattice_nodes(case)
    cells = flood_cells(case)
    flood = cells * flood_bytes_per_cell()
    nm, v, fr, rd, b = case.numerics, case.viscosity, case.friction, case.redistribution, case.bed
    bed = ("flat (no bed term)" if not (b.shapes or b.dem) else
           ", ".join(filter(None, [f"{len(b.shapes)} shape(s)" if b.shapes else "",
                                   f"DEM {b.dem}" if b.dem else ""])))
    if b.dem:                                   # its NODATA cells and what is done with them
        dem = beside_case(case.path, b.dem)
        if scan(dem, "DEM")["nodata"]:
            walls = sum(1 for k in case.derived if k.startswith("nodata:"))
            bed += (f" ({dem_nodata(dem).count} NODATA cells: " + (
                f"walls ({walls} obstacles)" if b.nodata == "wall" else
                "filled along their rows, then columns") + ")")
    fp = case.footprints
    if fp:
        bed += (f"; {len(fp)} building(s) from footprint files, " + (
            "solid (obstacles)" if case.buildings.mode == "solid" else
            f"raised {case.buildings.height:g} m"))
    level = rest_level(case)
    wb = ("not needed" if not (b.shapes or b.dem) else "off ([bed] well_balanced = false)"
          if not b.well_balanced else f"on (still water at {level:g} m)" if level is not None
          else f"off (the {case.case.scene} scene has no still-water state)")
    sides = f"x {case.domain.x_lo} / {case.domain.x_hi}" + (
        f", y {case.domain.y_lo} / {case.domain.y_hi}" if case.case.dim == 2 else "")
    lines = [
        f"{case.path}: valid. {case.case.dim}D {case.case.scene}, {n} particles at t = 0 "
        f"(lattice of {nodes} nodes, spacing {case.particles.spacing:g} m)",
        f"memory: about {(n * BYTES_PER_PARTICLE + nodes * BYTES_PER_NODE + flood) / 1e6:.3g} MB "
        f"in all (set-up peak; {(n * BYTES_PER_PARTICLE + flood) / 1e6:.3g} MB while running"
        + (f", of which the flood map's {cells} cells {flood / 1e6:.3g} MB" if cells else "") + ")",
        f"momentum: {nm.momentum}; kernel {nm.kernel}, {nm.kernel_shape}; {nm.integrator} at CFL "
        f"{nm.cfl:g}",
        f"viscosity: alpha {v.alpha:g}, beta {v.beta:g}, switch {v.switch}",
        *([describe(case.chosen)] if case.chosen else []),
        f"bed: {bed}; well-balancing {wb}; terrain-following {b.terrain_following}",
        "friction: " + (", ".join(filter(None, [
            f"Manning n = {fr.manning:g}" + (" elsewhere" if fr.manning_map or case.friction_zones
                                            else ""),
            f"map {fr.manning_map} ({fr.manning_map_sampling})" if fr.manning_map else "",
            f"{len(case.friction_zones)} zone(s)" if case.friction_zones else ""]))
            if fr.manning > 0 or fr.manning_map or case.friction_zones else "off"),
        "redistribution: " + (f"every {rd.every} steps" if rd.every else "off")
        + (f", at disorder {rd.disorder:g}" if rd.disorder else ""),
        f"boundaries: {sides}; {len(case.obstacles)} obstacle(s); {len(case.gauges)} gauge(s)",
        f"parallel: strips along {'xy'[axis]} ([parallel] axis = {case.parallel.axis}), balanced "
        f"by {case.parallel.balance}",
        f"run: to t = {case.run.t_end:g} s" + (f", wall limit {case.run.wall_limit:g} s"
                                              if case.run.wall_limit else ""),
    ]
    print("\n".join(lines))
    return 0
