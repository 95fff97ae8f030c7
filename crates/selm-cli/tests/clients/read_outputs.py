"""Reads a run's outputs with the clients users read them with, and prints what they saw as
JSON (tests/clients.rs compares it with what selm wrote). Usage:

    read_outputs.py xyz TRAJECTORY     (ASE, MDAnalysis, OVITO)
    read_outputs.py vti FILE
    read_outputs.py vtp FILE
    read_outputs.py pvd FILE           (the collection's timesteps, each file by VTK)
    read_outputs.py h5md FILE          (h5py, then MDAnalysis's H5MD reader)
    read_outputs.py h5md_same FILE OTHER   (every dataset of FILE equal in OTHER)
"""
import json
import sys


def xyz(path):
    import ase.io
    import MDAnalysis

    frames = ase.io.read(path, index=":")
    out = {
        "ase_frames": len(frames),
        "ase_atoms": len(frames[0]),
        "ase_symbols": sorted(set(frames[-1].get_chemical_symbols())),
        "ase_types": sorted(set(int(t) for t in frames[-1].arrays["type"])),
        "ase_cell": frames[-1].cell.array.tolist(),
        "ase_pbc": [bool(p) for p in frames[-1].pbc],
        "ase_last_positions": frames[-1].positions[:3].tolist(),
        "ase_info": {k: float(frames[-1].info[k]) for k in ("Step", "Strain", "FrameStrain")},
    }
    u = MDAnalysis.Universe(path)  # as the docs say: the .xyz name is recognised
    out["mda_frames"] = len(u.trajectory)
    out["mda_atoms"] = len(u.atoms)
    u.trajectory[-1]
    out["mda_last_positions"] = u.atoms.positions[:3].astype(float).tolist()
    out["mda_names"] = sorted(set(u.atoms.names))
    # OVITO (pip `ovito`): its cell matrix holds the cell vectors as columns, then the origin
    from ovito.io import import_file

    pipeline = import_file(path)
    out["ovito_frames"] = pipeline.source.num_frames
    last = pipeline.compute(pipeline.source.num_frames - 1)
    out["ovito_particles"] = last.particles.count
    cell = last.cell[...]
    out["ovito_cell"] = [[float(cell[i][j]) for i in range(3)] for j in range(3)]
    out["ovito_last_positions"] = last.particles.positions[:3].astype(float).tolist()
    return out


def vti(path):
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy

    r = vtk.vtkXMLImageDataReader()
    r.SetFileName(path)
    r.Update()
    img = r.GetOutput()
    v = vtk_to_numpy(img.GetPointData().GetArray("velocity"))
    d = img.GetDirectionMatrix()
    return {
        "points": img.GetNumberOfPoints(),
        "dimensions": list(img.GetDimensions()),
        "spacing": list(img.GetSpacing()),
        "components": int(v.shape[1]),
        "finite": bool(abs(v).max() < float("inf")),
        "mean": v.mean(axis=0).tolist(),
        "rms": float((v ** 2).mean() ** 0.5),
        "direction": [[d.GetElement(i, j) for j in range(3)] for i in range(3)],
    }


def vtp(path):
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy

    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(path)
    r.Update()
    p = r.GetOutput()
    species = vtk_to_numpy(p.GetPointData().GetArray("species"))
    force = vtk_to_numpy(p.GetPointData().GetArray("force"))
    return {
        "points": p.GetNumberOfPoints(),
        "lines": p.GetNumberOfLines(),
        "polys": p.GetNumberOfPolys(),
        "species": sorted(set(int(s) for s in species)),
        "force_components": int(force.shape[1]),
        "first_point": list(p.GetPoint(0)),
    }


def pvd(path):
    """A ParaView collection (.pvd) read as ParaView's PVD reader reads it: the <DataSet
    timestep= file=> entries in order, each file opened by VTK's XML reader of its kind
    (ParaView itself is not pip-installable; its PVD reader is this collection reader)."""
    import os
    import xml.etree.ElementTree as ET

    import vtk

    root = ET.parse(path).getroot()
    assert root.tag == "VTKFile" and root.get("type") == "Collection", root.attrib
    out = {"timesteps": [], "points": []}
    for ds in root.iter("DataSet"):
        out["timesteps"].append(float(ds.get("timestep")))
        f = os.path.join(os.path.dirname(path), ds.get("file"))
        r = vtk.vtkXMLImageDataReader() if f.endswith(".vti") else vtk.vtkXMLPolyDataReader()
        r.SetFileName(f)
        r.Update()
        out["points"].append(r.GetOutput().GetNumberOfPoints())
    return out


def h5md(path):
    import h5py
    import MDAnalysis
    import numpy as np

    f = h5py.File(path, "r")
    all_ = f["particles/all"]
    pos = all_["position"]
    edges = all_["box/edges"]
    out = {
        "version": f["h5md"].attrs["version"].tolist(),
        "creator": str(f["h5md/creator"].attrs["name"]),
        "author": str(f["h5md/author"].attrs["name"]),
        "dimension": int(all_["box"].attrs["dimension"]),
        "boundary": [str(b) for b in all_["box"].attrs["boundary"]],
        "position_unit": str(pos["value"].attrs["unit"]),
        "time_unit": str(pos["time"].attrs["unit"]),
        "edges_unit": str(edges["value"].attrs["unit"]),
        "maxshape": list(pos["value"].maxshape),
        "step": pos["step"][()].tolist(),
        "time": pos["time"][()].tolist(),
        "edges_step": edges["step"][()].tolist(),
        "edges": edges["value"][()].tolist(),
        "positions": pos["value"][()].tolist(),
        "unwrapped": all_["unwrapped_position/value"][()].tolist(),
        "species": all_["species"][()].tolist(),
        "species_names": [str(n) for n in all_["species"].attrs["names"]],
        "id": all_["id"][()].tolist(),
        "connectivity": {},
        "observables": {},
    }
    for name, el in f["connectivity"].items():
        series = isinstance(el, h5py.Group)
        value = el["value"] if series else el
        out["connectivity"][name] = {
            "series": series,
            "particles_group": f[el.attrs["particles_group"]].name,
            "value": value[()].tolist(),
            "step": el["step"][()].tolist() if series else None,
        }
    for name, el in f["observables"].items():
        out["observables"][name] = {
            "step": el["step"][()].tolist(),
            "value": el["value"][()].tolist(),
            "unit": str(el["value"].attrs["unit"]) if "unit" in el["value"].attrs else None,
        }
    n = pos["value"].shape[1]
    f.close()
    # MDAnalysis converts to its units (Angstrom, ps); H5MD carries no topology, so an
    # empty universe of n atoms takes the trajectory
    u = MDAnalysis.Universe.empty(n, trajectory=True)
    u.load_new(path, format="H5MD")
    frames = []
    for ts in u.trajectory:
        frames.append({
            "time": float(ts.time),
            "step": int(ts.data["step"]),
            "dimensions": [float(d) for d in ts.dimensions],
            "positions": ts.positions.astype(np.float64).tolist(),
            "strain": float(ts.data["strain"]),
        })
    out["mda"] = {"frames": frames, "units": dict(u.trajectory.units)}
    return out


def h5md_same(path, other):
    import h5py
    import numpy as np

    a, b = h5py.File(path, "r"), h5py.File(other, "r")
    seen, differ = [], []

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset) and obj.dtype.kind in "fiu":
            seen.append(name)
            if name not in b or not np.array_equal(obj[()], b[name][()]):
                differ.append(name)

    a.visititems(visit)
    return {"datasets": len(seen), "differ": differ,
            "frames": [a["particles/all/position/value"].shape[0],
                       b["particles/all/position/value"].shape[0]]}


if __name__ == "__main__":
    kind, path = sys.argv[1], sys.argv[2]
    if kind == "h5md_same":
        print(json.dumps(h5md_same(path, sys.argv[3])))
    else:
        print(json.dumps({"xyz": xyz, "vti": vti, "vtp": vtp, "pvd": pvd, "h5md": h5md}[kind](path)))
