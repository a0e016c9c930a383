"""Rebalancing on one rank (the serial stand-in communicator) and the strip arithmetic behind it:
the histogram's edges, the widths every strip needs, and how many strips fit."""
import numpy as np
import pytest

from parsw.boundaries import Boundaries, Open, Wall
from parsw.parallel import serial
from parsw.parallel.domain import Domain
from parsw.parallel.strips import owner_of

COLLECTIVES = {"allreduce", "Allreduce", "allgather", "Allgather", "gather", "bcast", "Bcast",
               "reduce", "Reduce", "scatter", "scan", "exscan", "alltoall", "Barrier"}


class Counting:
    """A communicator that counts the collective calls made on it (by name)."""

    def __init__(self, comm):
        self._comm = comm
        self.calls = {}

    def __getattr__(self, name):
        attr = getattr(self._comm, name)
        if name in COLLECTIVES:
            def counted(*args, **kwargs):
                self.calls[name] = self.calls.get(name, 0) + 1
                return attr(*args, **kwargs)
            return counted
        return attr

    @property
    def total(self):
        return sum(self.calls.values())


def _domain(size=1, lo=0.0, hi=10.0):
    """A Domain on the 1-rank stand-in (size > 1: a communicator claiming more ranks, for the
    arithmetic only: no collective is called)."""
    comm = serial.SerialComm()
    if size > 1:
        comm.Get_size = lambda: size
    return Domain(np.linspace(lo, hi, size + 1), Boundaries(Wall(0, 0, lo), Wall(0, 1, hi)),
                  comm=comm)


@pytest.mark.parametrize("by", ["count", "work"])
def test_a_rebalancing_on_the_serial_stand_in_takes_three_collectives(by):
    """One strip: the range, the histogram and the alltoall (no edge to refine)."""
    counting = Counting(serial.SerialComm())
    dom = Domain(np.array([-np.inf, np.inf]), comm=counting)
    x = np.random.default_rng(1).uniform(0, 5, 100)
    out = dom.rebalance({"x": x}, x, weights=np.ones(100) if by == "work" else None)
    assert counting.calls == {"Allreduce": 2, "alltoall": 1}
    assert np.array_equal(np.sort(out["x"]), np.sort(x))
    assert list(dom.edges) == [-np.inf, np.inf]


def test_histogram_cuts_split_the_work_evenly():
    dom = _domain()
    rng = np.random.default_rng(4)
    x = np.concatenate([rng.normal(2.0, 0.01, 3000), rng.uniform(0, 10, 1000)])
    w = 1.0 + 3.0 * (x > 5.0)
    be, counts, work = dom.histogram(x, w)
    assert counts.sum() == x.size and work.sum() == pytest.approx(w.sum())
    for k in (2, 3, 7):
        edges = dom.cuts(x, w, be, work, k)
        shares = np.bincount(owner_of(x, edges), weights=w, minlength=k)
        assert np.all(np.diff(edges) >= 0) and shares.max() / shares.mean() < 1.03, (k, shares)
    # no weights on some rank: by count
    assert dom.histogram(x, None)[2] is None
    assert dom.histogram(np.empty(0), None) is None


def test_strips_that_fit_and_widened_edges():
    dom = _domain(size=4)                                 # a walled 10 m channel, 4 ranks
    assert dom.strips_that_fit(0.0) == 4 and dom.strips_that_fit(2.5) == 4
    assert dom.strips_that_fit(3.0) == 3 and dom.strips_that_fit(6.0) == 1
    e = dom.widened(np.array([-np.inf, 0.5, 1.0, np.inf]), 3.0)      # 3 strips of 3 m
    assert np.all(dom.strip_widths(e, at_sides=True) >= 3.0 - 1e-12), e
    e = dom.widened(np.array([-np.inf, 0.5, np.inf]), 6.0)           # no room: equal shares
    assert e[1] == 5.0
    # 3 strips on 4 ranks: rank 2 empty between the second and the last; 1 strip: rank 0
    e = dom.spread(np.array([-np.inf, 3.0, 6.0, np.inf]))
    assert list(e) == [-np.inf, 3.0, 6.0, 6.0, np.inf]
    assert set(owner_of(np.linspace(0, 10, 101), e)) == {0, 1, 3}
    assert list(dom.spread(np.array([-np.inf, np.inf]))) == [-np.inf] + [np.inf] * 4
    # open ends: an end strip is unbounded, so every rank gets a strip
    comm = serial.SerialComm()
    comm.Get_size = lambda: 4
    open_ = Domain(np.linspace(0, 10, 5), Boundaries(Open(0, 0, -np.inf), Open(0, 1, np.inf)),
                   comm=comm)
    assert open_.strips_that_fit(100.0) == 4


def test_the_chain_skips_empty_strips():
    comm = serial.SerialComm()
    comm.Get_size = lambda: 4
    comm.Get_rank = lambda: 1
    dom = Domain(np.array([-np.inf, 3.0, 6.0, 6.0, np.inf]), comm=comm)
    assert list(dom.active) == [0, 1, 3] and (dom.left, dom.right) == (0, 3)
    assert list(dom.chain_edges) == [-np.inf, 3.0, 6.0, np.inf]
    lo, hi = dom.boundaries.x_lo, dom.boundaries.x_hi     # the end strips hold the ends' sides
    assert not dom.holds(lo) and not dom.holds(hi)        # (rank 1 is neither)
    comm.Get_rank = lambda: 2
    dom = Domain(np.array([-np.inf, 3.0, 6.0, 6.0, np.inf]), comm=comm)
    assert dom.empty and dom.left is None and dom.right is None
