#!/usr/bin/env python3
"""Writes a LAMMPS data file of Kremer-Grest bead-spring chains for selm (examples/data/).

Each chain is a random walk of bonds 0.97 sigma (the FENE + WCA bond length of the model)
whose beads keep at least --min-distance sigma from every bead placed before (periodic
images included), started at a random point of the cubic box. Positions are unwrapped
along each chain and written wrapped with image flags (atom style molecular), in nm: a
case reads the file with builder = "lammps_data" and scale = 1. Reproducible: the same
arguments give the same file.

    python3 scripts/make_kg_chains.py --chains 40 --beads 20 --box 80 --sigma 5 \\
        --out examples/data/kg-chains.data
"""

import argparse
import math
import random


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--chains", type=int, default=40)
    p.add_argument("--beads", type=int, default=20, help="beads per chain")
    p.add_argument("--box", type=float, default=80.0, help="cubic box edge [nm]")
    p.add_argument("--sigma", type=float, default=5.0, help="bead diameter sigma [nm]")
    p.add_argument("--min-distance", type=float, default=0.9, help="in sigma")
    p.add_argument("--seed", type=int, default=2026)
    p.add_argument("--out", required=True)
    a = p.parse_args()
    rng = random.Random(a.seed)
    box, sigma = a.box, a.sigma
    bond, dmin = 0.97 * sigma, a.min_distance * sigma
    bins = max(1, int(box // dmin))
    width = box / bins
    grid = {}  # bin -> wrapped positions placed there

    def key(x):
        return tuple(int((c % box) // width) % bins for c in x)

    def free(x):
        b = key(x)
        w = [c % box for c in x]
        for i in (-1, 0, 1):
            for j in (-1, 0, 1):
                for k in (-1, 0, 1):
                    for y in grid.get(((b[0] + i) % bins, (b[1] + j) % bins, (b[2] + k) % bins), ()):
                        d = [w[m] - y[m] for m in range(3)]
                        d = [c - box * round(c / box) for c in d]
                        if d[0] ** 2 + d[1] ** 2 + d[2] ** 2 < dmin * dmin:
                            return False
        return True

    def place(x):
        grid.setdefault(key(x), []).append([c % box for c in x])

    chains = []
    for c in range(a.chains):
        for attempt in range(1000):
            start = [rng.uniform(0, box) for _ in range(3)]
            if free(start):
                break
        else:
            raise SystemExit(f"chain {c}: no free starting point; use a larger box or fewer chains")
        chain = [start]
        place(start)
        while len(chain) < a.beads:
            for attempt in range(1000):
                u = [rng.gauss(0, 1) for _ in range(3)]
                n = math.sqrt(sum(v * v for v in u))
                x = [chain[-1][m] + bond * u[m] / n for m in range(3)]
                if free(x):
                    break
            else:
                raise SystemExit(f"chain {c}: stuck at bead {len(chain)}; use a larger box or fewer chains")
            chain.append(x)
            place(x)
        chains.append(chain)

    n_atoms = a.chains * a.beads
    n_bonds = a.chains * (a.beads - 1)
    out = [
        f"Kremer-Grest chains for selm: {a.chains} x {a.beads} beads, sigma {sigma} nm, "
        f"box {box} nm, seed {a.seed} (scripts/make_kg_chains.py)",
        "",
        f"{n_atoms} atoms",
        "1 atom types",
        f"{n_bonds} bonds",
        "1 bond types",
        "",
        f"0.0 {box} xlo xhi",
        f"0.0 {box} ylo yhi",
        f"0.0 {box} zlo zhi",
        "",
        "Masses",
        "",
        "1 1.0",
        "",
        "Atoms # molecular",
        "",
    ]
    for c, chain in enumerate(chains):
        for b, x in enumerate(chain):
            img = [math.floor(v / box) for v in x]
            w = [x[m] - img[m] * box for m in range(3)]
            i = c * a.beads + b + 1
            out.append(f"{i} {c + 1} 1 {w[0]:.6f} {w[1]:.6f} {w[2]:.6f} {img[0]} {img[1]} {img[2]}")
    out += ["", "Bonds", ""]
    k = 0
    for c in range(a.chains):
        for b in range(a.beads - 1):
            k += 1
            i = c * a.beads + b + 1
            out.append(f"{k} 1 {i} {i + 1}")
    with open(a.out, "w") as f:
        f.write("\n".join(out) + "\n")


if __name__ == "__main__":
    main()
