#!/usr/bin/env python3
"""Accuracy against cost of the schemes on Kremer-Grest chains (docs/physics.md, "Pairs").

The model of examples/kremer-grest-shear.toml at equilibrium (its [shear], [analysis] and
[sweep] left out): 40 chains of 20 beads, FENE bonds with WCA between all beads. Each
scheme and dt runs 1000 ns of burn-in and 1e4 ns of frames every 20 ns, one thread, two
runs at a time. Prints, against Euler-Maruyama with the drift at the smallest dt: the
error of <b^2> (bond length) with its blocking error, the chi^2 per degree of freedom of
the bond-length histogram (frames counted as independent, so its floor is about 2, not 1:
read it against the other runs), <R_g^2> with its blocking error (20-bead chains relax
over thousands of ns, so 1e4 ns does not resolve R_g to 1 %), and the wall time per ns of
simulated time. A run that goes unstable says so. Needs numpy. Not a test.

    python3 scripts/kg_accuracy.py --selm target/release/selm --out target/kg-accuracy
"""

import argparse
import concurrent.futures
import pathlib
import subprocess
import time

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[1]
RUNS = [("euler_maruyama", 0.125), ("euler_maruyama", 0.25), ("euler_maruyama", 0.5),
        ("euler_maruyama", 1.0), ("midpoint", 0.5), ("midpoint", 1.0), ("midpoint", 2.0),
        ("leimkuhler_matthews", 0.5), ("leimkuhler_matthews", 1.0), ("leimkuhler_matthews", 2.0)]
BURN, FRAMES, EVERY = 1000.0, 10000.0, 20.0
CHAINS, BEADS, BOX = 40, 20, 80.0


def case_text():
    """The example without its shear, analysis and sweep tables, the data file absolute."""
    out, skip = [], False
    for line in (REPO / "examples" / "kremer-grest-shear.toml").read_text().splitlines():
        if line.startswith("["):
            skip = line.startswith(("[shear]", "[analysis]", "[sweep"))
        if not skip:
            out.append(line.replace('"data/', f'"{REPO}/examples/data/'))
    return "\n".join(out) + "\n"


def run(selm, case, out, scheme, dt):
    d = out / f"run-{scheme}-{dt}"
    steps = round((BURN + FRAMES) / dt)
    args = [selm, "run", case, "--out", d, "--threads", "1", "--set", f"integrator.scheme={scheme}",
            "--set", f"integrator.dt={dt}", "--set", f"integrator.steps={steps}",
            "--set", f"output.trajectory_every={max(1, round(EVERY / dt))}",
            "--set", f"output.thermo_every={steps}", "--set", "output.stress_every=0"]
    t0 = time.perf_counter()
    ok = subprocess.run(args, capture_output=True).returncode == 0
    return (scheme, dt), d / "trajectory.xyz", ok, (time.perf_counter() - t0) / (BURN + FRAMES)


def frames(path):
    with open(path) as f:
        while line := f.readline():
            n = int(line)
            t = float(f.readline().split("Time=")[1].split()[0])
            x = np.array([[float(v) for v in f.readline().split()[1:4]] for _ in range(n)])
            yield t, x


def block_se(a):
    """The largest standard error over levels of blocking (an upper value)."""
    a = np.asarray(a)
    best = a.std(ddof=1) / np.sqrt(len(a))
    while len(a) >= 32:
        a = 0.5 * (a[0:len(a) // 2 * 2:2] + a[1:len(a) // 2 * 2:2])
        best = max(best, a.std(ddof=1) / np.sqrt(len(a)))
    return best


def measure(path):
    b2, rg2, hist = [], [], []
    edges = np.linspace(3.5, 7.0, 36)
    for t, x in frames(path):
        if t < BURN:
            continue
        c = x.reshape(CHAINS, BEADS, 3)
        d = np.diff(c, axis=1)
        d -= BOX * np.round(d / BOX)
        b = np.sqrt((d ** 2).sum(-1))
        b2.append((b ** 2).mean())
        hist.append(np.histogram(b.ravel(), edges)[0])
        u = np.concatenate([c[:, :1], c[:, :1] + np.cumsum(d, axis=1)], axis=1)
        rg2.append(((u - u.mean(1, keepdims=True)) ** 2).sum(-1).mean())
    return np.array(b2), np.array(rg2), np.array(hist).sum(0)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--selm", default=str(REPO / "target" / "release" / "selm"))
    p.add_argument("--out", default=str(REPO / "target" / "kg-accuracy"))
    a = p.parse_args()
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    case = out / "kg-equilibrium.toml"
    case.write_text(case_text())
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        done = list(pool.map(lambda r: run(a.selm, case, out, *r), RUNS))
    results = {k: (measure(path), wall) for k, path, ok, wall in done if ok}
    (rb2, _, rh), _ = results[RUNS[0]]
    rp = rh / rh.sum()
    print("scheme               dt     <b^2> err %  s.e. %  hist chi2/dof  <Rg^2> [nm^2]  s.e.  wall s / ns")
    for k, _, ok, _ in done:
        if not ok:
            print(f"{k[0]:<20} {k[1]:<6} unstable")
            continue
        (b2, rg2, h), wall = results[k]
        m = rh > 20
        pr = h / h.sum()
        chi2 = (((pr - rp)[m]) ** 2 / (rp[m] / h.sum() + rp[m] / rh.sum())).sum() / m.sum()
        err = 100 * (b2.mean() / rb2.mean() - 1)
        se = 100 * np.hypot(block_se(b2) / b2.mean(), block_se(rb2) / rb2.mean())
        print(f"{k[0]:<20} {k[1]:<6} {err:+11.3f} {se:7.3f} {chi2:14.2f} {rg2.mean():14.2f} "
              f"{block_se(rg2):5.2f} {wall:12.5f}")


if __name__ == "__main__":
    main()
