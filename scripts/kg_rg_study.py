#!/usr/bin/env python3
"""Chain size of Kremer-Grest chains against their length in equilibrium (docs/results.md).

For each N, writes a LAMMPS data file of a dilute set of chains (scripts/make_kg_chains.py),
runs it with selm (the model of examples/kremer-grest-shear.toml without shear), reads the
trajectory back (chains made whole along their bonds by the nearest image of each bond in
the frame's lattice) and measures the radius of gyration R_g of every chain in every frame
after the transient. The error of <R_g^2> is from blocks of frames; the exponent nu of R_g ~
N^nu is the least-squares slope of ln R_g against ln N, with its error from those errors.

    python3 scripts/kg_rg_study.py --selm target/release/selm --out target/kg-rg
"""

import argparse
import math
import os
import pathlib
import subprocess
import sys

REPO = pathlib.Path(__file__).resolve().parents[1]

CASE = """version = 1
name = "kg-rg-{n}"
seed = {seed}
[mesh]
cells = [{cells}, {cells}, {cells}]
spacing = 5.0
[integrator]
dt = 0.5
steps = {steps}
drift = "rfd"
[bonds.fene]
type = "fene"
stiffness = 2.9932e6
max_extension = 7.5
[pairs.excluded_volume]
type = "wca"
epsilon = 2.4944e6
sigma = 5.0
exclude = "none"
[[particles]]
builder = "lammps_data"
file = "chains.data"
atom_types = {{ 1 = "bead" }}
bond_types = {{ 1 = "fene" }}
[output]
thermo_every = 1000
trajectory_every = {every}
"""


def frames(path):
    """(lattice 3x3 rows, positions) of each frame of an extended XYZ file."""
    with open(path) as f:
        lines = f.read().splitlines()
    k = 0
    while k < len(lines):
        n = int(lines[k])
        comment = lines[k + 1]
        lat = [float(v) for v in comment.split('Lattice="')[1].split('"')[0].split()]
        pos = [[float(v) for v in lines[k + 2 + i].split()[1:4]] for i in range(n)]
        yield [lat[0:3], lat[3:6], lat[6:9]], pos
        k += n + 2


def nearest(d, lat):
    """d minus the lattice vector that makes it shortest (the cell's nearest image)."""
    # lattice a = (L1,0,0), b = (0,L2,0), c = (s L3, 0, L3): round along c, then b, then a
    c3 = round(d[2] / lat[2][2])
    d = [d[m] - c3 * lat[2][m] for m in range(3)]
    d[1] -= lat[1][1] * round(d[1] / lat[1][1])
    d[0] -= lat[0][0] * round(d[0] / lat[0][0])
    return d


def rg2(chain, lat):
    x = [chain[0]]
    for p, q in zip(chain, chain[1:]):
        d = nearest([q[m] - p[m] for m in range(3)], lat)
        x.append([x[-1][m] + d[m] for m in range(3)])
    c = [sum(v[m] for v in x) / len(x) for m in range(3)]
    return sum(sum((v[m] - c[m]) ** 2 for m in range(3)) for v in x) / len(x)


def block_error(series, blocks=8):
    n = len(series) // blocks
    means = [sum(series[b * n:(b + 1) * n]) / n for b in range(blocks)]
    m = sum(means) / blocks
    var = sum((v - m) ** 2 for v in means) / (blocks - 1)
    return m, math.sqrt(var / blocks)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--selm", default=str(REPO / "target" / "release" / "selm"))
    p.add_argument("--out", required=True)
    p.add_argument("--lengths", default="10,20,40")
    p.add_argument("--chains", type=int, default=8)
    p.add_argument("--cells", type=int, default=24)
    p.add_argument("--steps", type=int, default=40000)
    p.add_argument("--every", type=int, default=500)
    p.add_argument("--transient", type=float, default=0.2, help="fraction of the frames left out")
    a = p.parse_args()
    out = pathlib.Path(a.out)
    rows = []
    for n in [int(v) for v in a.lengths.split(",")]:
        d = out / f"n{n}"
        d.mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, str(REPO / "scripts" / "make_kg_chains.py"), "--chains", str(a.chains),
                        "--beads", str(n), "--box", str(5.0 * a.cells), "--sigma", "5", "--seed", str(100 + n),
                        "--out", str(d / "chains.data")], check=True)
        (d / "case.toml").write_text(CASE.format(n=n, seed=7 + n, cells=a.cells, steps=a.steps, every=a.every))
        r = subprocess.run([a.selm, "run", str(d / "case.toml"), "--out", str(d / "run")],
                           capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"N = {n}: selm run failed:\n{r.stdout}{r.stderr}")
        series = []
        for lat, pos in frames(d / "run" / "trajectory.xyz"):
            per = [rg2(pos[c * n:(c + 1) * n], lat) for c in range(a.chains)]
            series.append(sum(per) / len(per))
        series = series[int(a.transient * len(series)):]
        m, se = block_error(series)
        rows.append((n, m, se))
        print(f"N = {n:3d}: <R_g^2> = {m:8.3f} +- {se:.3f} nm^2, R_g = {math.sqrt(m):.3f} nm "
              f"({len(series)} frames)", flush=True)
    # ln R_g = nu ln N + c, weighted by the errors of ln R_g = (1/2) se / <R_g^2>
    xs = [math.log(n) for n, _, _ in rows]
    ys = [0.5 * math.log(m) for _, m, _ in rows]
    ws = [1.0 / (0.5 * se / m) ** 2 for _, m, se in rows]
    sw = sum(ws)
    mx = sum(w * x for w, x in zip(ws, xs)) / sw
    my = sum(w * y for w, y in zip(ws, ys)) / sw
    sxx = sum(w * (x - mx) ** 2 for w, x in zip(ws, xs))
    nu = sum(w * (x - mx) * (y - my) for w, x, y in zip(ws, xs, ys)) / sxx
    print(f"nu = {nu:.3f} +- {math.sqrt(1.0 / sxx):.3f} (R_g ~ N^nu; good solvent 0.588, ideal 0.5)")
    with open(out / "rg.csv", "w") as f:
        f.write("beads,rg2_mean_nm2,rg2_se_nm2\n")
        for n, m, se in rows:
            f.write(f"{n},{m:.6e},{se:.6e}\n")
        f.write(f"# nu = {nu:.4f} +- {math.sqrt(1.0 / sxx):.4f}\n")


if __name__ == "__main__":
    main()
