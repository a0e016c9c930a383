"""Pictures of a run: depth and velocity along the channel against the exact solution, and a
planform map of the particles coloured by depth (2D)."""
from parsw.io.atomic import atomic_path


def plot_dam_break(path, case, parts, profile, t):
    """PNG with the profile against the analytic solution (and a particle map in 2D).
    Returns False (and writes nothing) when matplotlib is not installed."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    rows = 3 if case.case.dim == 2 else 2
    fig, ax = plt.subplots(rows, 1, figsize=(9, 2.6 * rows), constrained_layout=True)
    ax[0].plot(profile["x"], profile["depth_exact"], "k--", lw=1, label="exact")
    ax[0].plot(profile["x"], profile["depth"], "C0", lw=1.2, label="parsw (SPH interpolation)")
    ax[0].set_ylabel("depth [m]")
    ax[0].legend(loc="upper right")
    ax[0].set_title(f"{case.case.name}: t = {t:.2f} s, {parts['x'].size} particles")
    ax[1].plot(profile["x"], profile["velocity_exact"], "k--", lw=1)
    ax[1].plot(profile["x"], profile["velocity"], "C1", lw=1.2)
    ax[1].set_ylabel("velocity [m/s]")
    if rows == 3:
        sc = ax[2].scatter(parts["x"], parts["y"], c=parts["depth"], s=2, cmap="viridis")
        ax[2].set_ylabel("y [m]")
        fig.colorbar(sc, ax=ax[2], label="depth [m]")
    ax[-1].set_xlabel("x [m]")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return True
