"""Reads a run's outputs with the clients users read them with, and prints what they saw as
JSON (tests/clients.rs compares it with what selm wrote). Usage:

    read_outputs.py xyz TRAJECTORY
    read_outputs.py vti FILE
    read_outputs.py vtp FILE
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
    u = MDAnalysis.Universe(path, format="XYZ")
    out["mda_frames"] = len(u.trajectory)
    out["mda_atoms"] = len(u.atoms)
    u.trajectory[-1]
    out["mda_last_positions"] = u.atoms.positions[:3].astype(float).tolist()
    out["mda_names"] = sorted(set(u.atoms.names))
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


if __name__ == "__main__":
    kind, path = sys.argv[1], sys.argv[2]
    print(json.dumps({"xyz": xyz, "vti": vti, "vtp": vtp}[kind](path)))
