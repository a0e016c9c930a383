"""Momentum forms: the ways parsw writes the internal force of the shallow-water momentum equation
(physics.md 3), one entry each in FORMS, chosen by `[numerics] momentum`. Adding a form is adding
one entry here (and its kernel in kernels/momentum.py if it needs a new pair sweep); physics.py
dispatches through the entry and config.py offers its name.

An entry says:
    sweep          the pair sweep: sweep(loc, b, sl, sup, grid, num, n_owned, ax, ay, rate) -> pairs,
                   where loc holds the local (owned + ghost) arrays (Local), b the owned
                   particles' renormalisation matrices (None unless `renormalised`), sl the local
                   viscosity switch; it writes the accelerations and the continuity rate
                   sum_j m_j v_ij . grad W of the owned particles
    surface        its internal force is -g grad eta with the bed inside it (the eta-gradient
                   form): no -g grad b bed term is added, the ghosts carry eta, and still water is
                   at rest exactly once the bed the particles see is corrected (well-balancing by
                   the bed correction alone); otherwise the bed term -g grad b is added and
                   well-balancing also removes the rest state's residual force
    renormalised   it needs the renormalisation matrix B of the owned particles
    ghost_b        ... and of the ghosts (gathered after the renormalisation sweep)
    reconstruct    it needs the velocity and depth gradients of owned particles and ghosts (a
                   MUSCL reconstruction: momentum.renormalise_dh computes them with B)
    hybrid         a blend by a shock sensor theta in [0, 1] of the owned particles (Local.shock:
                   ShallowWater.shock): (1 - theta) times the eta_mean form, theta times the
                   conservative Vila form with -g grad b; theta = 0 (the eta_mean form alone)
                   wherever the flow is not compressed sharply, the rest state included
"""
from collections import namedtuple
from dataclasses import dataclass
from typing import Callable

import numpy as np

from parsw.kernels.momentum import (accel_eta, accel_eta_mean, accel_variational, accel_vila,
                                    accel_vila_muscl)

Local = namedtuple("Local", "x y vx vy vol depth alpha eta b grad dh shock")
Local.__doc__ = """Local (owned + ghost) arrays of one evaluation; eta, b, grad (the velocity
gradient) and dh (the depth gradient) are None unless the form needs them (surface, ghost_b,
reconstruct); shock (the owned particles' sensor theta) is None unless the form is hybrid."""


@dataclass(frozen=True)
class MomentumForm:
    name: str
    meaning: str
    sweep: Callable
    surface: bool = False
    renormalised: bool = False
    ghost_b: bool = False
    reconstruct: bool = False
    hybrid: bool = False

    def bed_terms(self, p, bed, ax, ay, g, terrain, shock=None):
        """Add the bed to the accelerations in place. On entry ax, ay are the internal forces
        (-g grad eta for a surface form, bed included; for the hybrid form the share 1 - shock
        of the particle's force has the bed in it). bed: (b, bx, by, bxx, bxy, byy) at the
        owned particles. Terrain-following (physics.md 3): a = -[(g + v.K v - t.grad b) /
        (1 + |grad b|^2)] grad b - t with t the internal force without the bed."""
        _, bx, by, bxx, bxy, byy = bed
        if self.hybrid:
            w = 1.0 - shock              # the share of the force that has -g grad b in it
            if terrain:
                ax += w * g * bx
                ay += w * g * by
            else:
                ax -= shock * g * bx
                ay -= shock * g * by
                return
        if terrain:
            if self.surface and not self.hybrid:   # internal part: -g grad eta + g grad b = -g grad h
                ax += g * bx
                ay += g * by
            vkv = p.vx * (bxx * p.vx + bxy * p.vy) + p.vy * (bxy * p.vx + byy * p.vy)
            s = (g + vkv + ax * bx + ay * by) / (1.0 + bx * bx + by * by)
            ax -= s * bx
            ay -= s * by
        elif not self.surface:
            ax -= g * bx
            ay -= g * by

    @property
    def residual_balance(self):
        """Whether well-balancing also subtracts the rest state's residual force (the
        conservative forms: their summation-depth force and the analytic -g grad b do not cancel
        exactly; the hybrid form: its conservative share, removed in proportion theta)."""
        return not self.surface or self.hybrid


def _eta(loc, b, sl, sup, grid, num, n, ax, ay, rate):
    return accel_eta(loc.x, loc.y, loc.vx, loc.vy, loc.vol, loc.depth, loc.eta, b, sl, sup, grid,
                     num, n, ax, ay, rate)


def _eta_mean(loc, b, sl, sup, grid, num, n, ax, ay, rate):
    return accel_eta_mean(loc.x, loc.y, loc.vx, loc.vy, loc.vol, loc.depth, loc.eta, b, sl, sup,
                          grid, num, n, ax, ay, rate)


def _hybrid(loc, b, sl, sup, grid, num, n, ax, ay, rate):
    """a = (1 - theta) a_eta_mean + theta a_vila: the eta_mean sweep for every owned particle,
    the Vila sweep only for the pairs of those with theta > 0 (none: no second sweep)."""
    pairs = _eta_mean(loc, b, sl, sup, grid, num, n, ax, ay, rate)
    theta = loc.shock
    active = theta > 0.0
    if active.any():
        vax = np.empty(n)
        vay = np.empty(n)
        accel_vila(loc.x, loc.y, loc.vx, loc.vy, loc.vol, loc.depth, loc.b, sl, sup, grid, num,
                   n, active, vax, vay, np.empty(n))
        ax += theta * (vax - ax)
        ay += theta * (vay - ay)
    return pairs


def _variational(loc, b, sl, sup, grid, num, n, ax, ay, rate):
    return accel_variational(loc.x, loc.y, loc.vx, loc.vy, loc.vol, loc.depth, loc.alpha, sl, sup,
                             grid, num, n, ax, ay, rate)


def _vila(loc, b, sl, sup, grid, num, n, ax, ay, rate):
    return accel_vila(loc.x, loc.y, loc.vx, loc.vy, loc.vol, loc.depth, loc.b, sl, sup, grid, num,
                      n, np.ones(n, np.bool_), ax, ay, rate)


def _vila_muscl(loc, b, sl, sup, grid, num, n, ax, ay, rate):
    return accel_vila_muscl(loc.x, loc.y, loc.vx, loc.vy, loc.vol, loc.depth, loc.b, loc.grad,
                            loc.dh, sl, sup, grid, num, n, ax, ay, rate)


FORMS = {f.name: f for f in [
    MomentumForm("variational", "the variational form (Bonet & Rodriguez-Paz 2005): conservative, "
                 "no matrix", _variational),
    MomentumForm("vila", "Vila's form with renormalisation (the paper's eq. 9): conservative, "
                 "first-order consistent", _vila, renormalised=True, ghost_b=True),
    MomentumForm("eta_gradient", "-g grad(h + b), renormalised: exactly still at rest, not "
                 "conservative", _eta, surface=True, renormalised=True),
    MomentumForm("vila_muscl", "Vila's form with the Riemann pressure of van Leer-limited MUSCL "
                 "states at each pair's midpoint: conservative, second order where smooth "
                 "(a smaller error than vila's on a dam break, for more work per pair)",
                 _vila_muscl, renormalised=True, ghost_b=True, reconstruct=True),
    MomentumForm("eta_mean", "the eta-gradient form with each pair's mean depth: exactly still "
                 "at rest, the hydrostatic force's difference across a jump", _eta_mean,
                 surface=True, renormalised=True),
    MomentumForm("hybrid", "the eta_mean form, blended into Vila's conservative form with "
                 "-g grad b where a shock sensor sees a bore or a jump: exactly still at rest, "
                 "conservative across shocks", _hybrid, surface=True, renormalised=True,
                 ghost_b=True, hybrid=True),
]}
