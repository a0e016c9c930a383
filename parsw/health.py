"""A run that goes wrong stops and says so: after every step the state is checked (every field
finite, every depth, volume and smoothing length positive), and before every step the CFL step is
compared with `run.dt_min` (default 1e-4 of the first step). A fault stops every rank in the same
step with a RunFault naming the step, the time, the particle and the likely cause; `parsw run`
writes a diagnostic snapshot (fault.h5) and exits with status 3.

Every check is collective: each rank finds its own worst particle, the ranks agree on one, and
all raise the same RunFault, so no rank is left waiting in a collective.

Any other exception raised inside the time loop (the physics, the boundaries, redistribution)
becomes a RunFault too (`error_fault`), with the exception named and a diagnosis. One raised on
every rank alike (after a collective reduction: a redistribution that found no wet node) is
`collective`, and the ranks write fault.h5 together; one raised on one rank only is not: that
rank writes its own particles and ends every rank (MPI Abort), as no collective can be reached."""
import numpy as np

from parsw.parallel.mpi import MPI

CHECKED = ("x", "y", "vx", "vy", "depth", "hsml", "alpha", "volume", "mxx", "mxy", "myy")
POSITIVE = ("depth", "hsml", "volume")
DT_MIN_FRACTION = 1e-4

CAUSES = {
    "non-finite": "the step was unstable: a CFL number too high for this flow, too little "
                  "viscosity ([viscosity] alpha), or a particle pressed onto a wall or an obstacle",
    "non-positive": "a particle lost its water: a volume or smoothing length driven to zero, "
                    "or a depth solve that diverged",
    "dt": "the time step collapsed: a particle is very fast for its smoothing length (a thin "
          "front with too little viscosity, [viscosity] alpha; a particle trapped against a wall); "
          "lowering [run] dt_min only lets it crawl on",
    "redistribution": "redistribution found no lattice node to put water on: the water inside "
                      "the domain is thinner than [particles] wet_depth at every node, or its "
                      "Shepard sums are below [redistribution] shepard_min (a film spread thinner "
                      "than the lattice resolves); a finer spacing, a lower wet_depth, or "
                      "[redistribution] every = 0",
    "decomposition": "the ranks' strips cannot serve the flow as it is now (a strip narrower "
                     "than the kernel supports reaching into it, as when all the water is in one "
                     "corner of the domain); run on fewer ranks",
    "error": "an error in the solver itself, not in the case's physics: please report it with "
             "the case file and fault.h5",
    "newton": "the Newton-Raphson depth solve did not converge: particles packed far closer than "
              "the lattice (an impact), or [numerics] depth_tol too tight",
}


class RunFault(RuntimeError):
    """The run cannot go on; the message says where, at which particle, and why (likely)."""

    def __init__(self, message, step, t, collective=True):
        super().__init__(message)
        self.step, self.t = step, t
        self.collective = collective     # raised on every rank alike (fault.h5 written together)


def describe(p, i):
    """Text naming owned particle i of p."""
    return (f"particle gid {int(p.gid[i])} at x = {p.x[i]:.6g} m, y = {p.y[i]:.6g} m, depth "
            f"{p.depth[i]:.4g} m, velocity ({p.vx[i]:.4g}, {p.vy[i]:.4g}) m/s, smoothing length "
            f"{p.hsml[i]:.4g} m")


def _lor():
    return MPI.LOR


def _agree(comm, local):
    """The first rank's non-None `local` (what, particle text), or None on every rank."""
    found = comm.allgather(local)
    return next((f for f in found if f is not None), None)


def check_state(p, comm, step, t):
    """Collective: raise RunFault on every rank if any owned field is non-finite or a depth,
    volume or smoothing length is not positive."""
    local = None
    for name in CHECKED:
        a = getattr(p, name)
        bad = ~np.isfinite(a)
        if bad.any():
            local = (f"{name} is not finite", "non-finite", describe(p, int(np.argmax(bad))))
            break
    if local is None:
        for name in POSITIVE:
            a = getattr(p, name)
            if p.n and a.min() <= 0.0:
                local = (f"{name} = {a.min():.4g} <= 0", "non-positive",
                         describe(p, int(np.argmin(a))))
                break
    if not bool(comm.allreduce(local is not None, op=_lor())):     # the usual step: one flag
        return
    fault = _agree(comm, local)
    if fault is not None:
        what, cause, who = fault
        raise RunFault(f"step {step}, t = {t:.6g} s: {what} at {who}. Likely cause: "
                       f"{CAUSES[cause]}.", step, t)


def check_step(dt, dt_min, dt_first, p, hsml, g, comm, step, t, extra=0.0):
    """Collective (dt is global): raise RunFault on every rank if the CFL step dt fell below
    dt_min, naming the particle with the smallest CFL time l / (c + |v| + extra) (hsml: the
    smoothing lengths the step uses; extra: the viscous signal speed, kernels/cfl.py)."""
    if dt >= dt_min:
        return
    local = None
    if p.n:
        speed = np.sqrt(g * np.maximum(p.depth, 0.0)) + np.hypot(p.vx, p.vy) + extra
        tc = hsml / np.where(speed > 0, speed, np.inf)
        i = int(np.argmin(tc))
        local = (float(tc[i]), describe(p, i))
    found = [f for f in comm.allgather(local) if f is not None]
    who = min(found)[1] if found else "no particle"
    raise RunFault(f"step {step}, t = {t:.6g} s: the time step {dt:.3g} s fell below dt_min = "
                   f"{dt_min:.3g} s ({dt / dt_first:.2g} of the first step {dt_first:.3g} s); "
                   f"the limiting particle: {who}. Likely cause: {CAUSES['dt']}.", step, t)


def newton_fault(message, step, t):
    """The RunFault of a depth solve that did not converge (raised on every rank)."""
    return RunFault(f"step {step}, t = {t:.6g} s: {message}. Likely cause: {CAUSES['newton']}.",
                    step, t)


def error_fault(exc, step, t, p, cause="error", collective=False):
    """The RunFault of an exception `exc` raised inside the time loop at `step` (t: the time the
    step was to reach), naming it, the owned particles of this rank (p) and the likely cause
    (a CAUSES key). collective: `exc` was raised on every rank alike."""
    where = "no particle on this rank"
    if p is not None and p.n:
        i = int(np.argmax(np.where(np.isfinite(p.depth), p.depth, np.inf)))
        where = f"{p.n} particles on this rank, the deepest {describe(p, i)}"
    text = str(exc) or "(no message)"
    return RunFault(f"step {step}, t = {t:.6g} s: {type(exc).__name__}: {text} ({where}). "
                    f"Likely cause: {CAUSES[cause]}.", step, t, collective)
