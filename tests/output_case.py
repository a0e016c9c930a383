"""A small 2D dam break with every output on, for the output tests (serial and MPI)."""
from pathlib import Path

CASE = """
[case]
name = "out2d"
dim = 2
scene = "dam_break"
[domain]
x = [0.0, 2000.0]
y = [0.0, 50.0]
[dam_break]
dam_x = 1000.0
depth_upstream = 10.0
[particles]
spacing = 10.0
[numerics]
momentum = "vila"
[run]
t_end = {t_end}
[output]
snapshot_every = 2.5
checkpoint_every = {ckpt}
checkpoint_keep = 5
progress_every = 1e9
[gauges]
reservoir = [500.0, 25.0]
front = [1100.0, 12.0]
edge = [1000.0, 0.0]
dry = [1900.0, 10.0]
"""


def write_case(folder, t_end=10.0, ckpt=4.0, name="case.toml"):
    p = Path(folder) / name
    p.write_text(CASE.format(t_end=t_end, ckpt=ckpt))
    return p
