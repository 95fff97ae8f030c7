"""Writes a LAMMPS data file with LAMMPS itself (`write_data`, the serial LAMMPS of the
selm-lammps wheel) for each atom style selm reads, and prints, as JSON, what LAMMPS holds:
the unwrapped positions (`xu yu zu` of a dump, in id order), the image flags, and the bonds
and angles it was given (tests/clients.rs reads the files with selm and compares). Usage:

    lammps_write_data.py DIR

The box is triclinic with an xz tilt (0..40 nm on each axis, xz = 8); three chains cross
the periodic faces (x, y, z, and z with the tilt): each atom is created at its position
wrapped into the box and given its image flags, so LAMMPS writes wrapped positions with
images, and its unwrapped `xu yu zu` are the chains as placed. Types: atoms 1 (chain ends)
and 2 (middle), bonds 1 and 2, angles 1.
"""
import json
import math
import os
import sys

from selm_lammps.lammps import lammps

CHAINS = [
    # (molecule, bond type, positions): placed outside the box where they cross a face
    (1, 1, [(10.0, 10.0, -2.0), (10.5, 10.0, 1.0), (11.0, 10.0, 4.0), (11.5, 10.0, 7.0)]),
    (2, 1, [(36.0, 20.0, 20.0), (39.0, 20.0, 20.5), (42.0, 20.0, 21.0), (45.0, 20.0, 21.5)]),
    (3, 2, [(30.0, 38.0, 37.0), (30.5, 41.0, 38.0), (31.0, 42.0, 41.0)]),
]
STYLES = ["bond", "angle", "molecular", "full"]
L, XZ = 40.0, 8.0


def wrapped(x, y, z):
    """The position in the tilted box (cell vectors (L,0,0), (0,L,0), (XZ,0,L)) and its
    image flags."""
    iz = math.floor(z / L)
    x, z = x - iz * XZ, z - iz * L
    iy = math.floor(y / L)
    y = y - iy * L
    ix = math.floor((x - XZ * z / L) / L)  # along a1 in the tilted cell's coordinates
    x = x - ix * L
    return (x, y, z), (ix, iy, iz)


def write(directory, style):
    lmp = lammps(cmdargs=["-log", "none", "-screen", "none"])
    angles = style != "bond"
    types = "bond/types 2 extra/bond/per/atom 4 extra/special/per/atom 8"
    if angles:
        types += " angle/types 1 extra/angle/per/atom 4"
    lines = [
        "units lj",
        f"atom_style {style}",
        "boundary p p p",
        "region box prism 0 40 0 40 0 40 0 8 0",
        f"create_box 2 box {types}",
        "mass * 1.0",
    ]
    bonds, triples, atom = [], [], 0
    for mol, btype, chain in CHAINS:
        first = atom + 1
        for k, position in enumerate(chain):
            t = 1 if k in (0, len(chain) - 1) else 2
            (x, y, z), (ix, iy, iz) = wrapped(*position)
            atom += 1
            lines.append(f"create_atoms {t} single {x!r} {y!r} {z!r}")
            lines.append(f"set atom {atom} image {ix} {iy} {iz}")
        lines.append(f"set atom {first}*{atom} mol {mol}")
        for i in range(first, atom):
            lines.append(f"create_bonds single/bond {btype} {i} {i + 1}")
            bonds.append([btype, i, i + 1])
        if angles and mol != 3:
            for i in range(first, atom - 1):
                lines.append(f"create_bonds single/angle 1 {i} {i + 1} {i + 2}")
                triples.append([1, i, i + 1, i + 2])
    lines += [
        "pair_style zero 5.0",
        "pair_coeff * *",
        "bond_style zero",
        "bond_coeff *",
    ]
    if angles:
        lines += ["angle_style zero", "angle_coeff *"]
    data = os.path.join(directory, f"{style}.data")
    dump = os.path.join(directory, f"{style}.dump")
    lines += [
        f"write_data {data}",
        f"write_dump all custom {dump} id xu yu zu ix iy iz modify sort id",
    ]
    for line in lines:
        lmp.command(line)
    version = lmp.version()
    lmp.close()
    with open(dump) as f:
        rows = f.read().split("ITEM: ATOMS")[1].strip().splitlines()[1:]
    rows = [r.split() for r in rows]
    return {
        "file": data,
        "lammps_version": version,
        "unwrapped": [[float(x) for x in r[1:4]] for r in rows],
        "images": [[int(i) for i in r[4:7]] for r in rows],
        "bonds": bonds,
        "angles": triples,
    }


if __name__ == "__main__":
    out = {style: write(sys.argv[1], style) for style in STYLES}
    print(json.dumps(out))
