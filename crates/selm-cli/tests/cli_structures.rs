//! Structure files: a LAMMPS data file and an extended XYZ file in a case (paths relative
//! to the case file) give the system of the same structure written out in the case, bit
//! for bit; a box that is not the mesh's is refused naming both; the case's identity
//! follows the file's bytes.

mod common;

use common::*;
use std::path::Path;

/// Two bead-spring chains of 4 beads (types 1 and 2), FENE bonds, bending triples, in a
/// 40 x 40 x 40 box with an xz tilt, one bead across the face by its image flag.
const DATA: &str = "chains for selm (as LAMMPS write_data writes them)

8 atoms
2 atom types
6 bonds
1 bond types
4 angles
1 angle types

0.0 40.0 xlo xhi
0.0 40.0 ylo yhi
0.0 40.0 zlo zhi
0.0 8.0 0.0 xy xz yz

Masses

1 1.0
2 1.0

Atoms # full

1 1 1 0.0 18.0 10.0 38.0 0 0 -1
2 1 2 0.0 10.5 10.0 1.0 0 0 0
3 1 2 0.0 11.0 10.0 4.0 0 0 0
4 1 1 0.0 11.5 10.0 7.0 0 0 0
5 2 1 0.0 25.0 20.0 20.0 0 0 0
6 2 2 0.0 28.0 20.0 20.0 0 0 0
7 2 2 0.0 31.0 20.0 20.0 0 0 0
8 2 1 0.0 34.0 20.0 20.0 0 0 0

Bonds

1 1 1 2
2 1 2 3
3 1 3 4
4 1 5 6
5 1 6 7
6 1 7 8

Angles

1 1 1 2 3
2 1 2 3 4
3 1 5 6 7
4 1 6 7 8
";

fn head(cells: usize) -> String {
    format!(
        "version = 1
seed = 4
[mesh]
cells = [{cells}, {cells}, {cells}]
spacing = 4.0
[integrator]
dt = 0.5
steps = 20
[bonds.fene]
type = \"fene\"
stiffness = 1.0e5
max_extension = 6.0
[angles.bend]
type = \"bending\"
stiffness = 1.0e6
[pairs.ev]
type = \"wca\"
epsilon = 2.494e6
sigma = 2.5
[pairs.ev.species.end]
epsilon = 2.494e6
sigma = 3.0
[output]
thermo_every = 5
trajectory_every = 5
stress_every = 5
"
    )
}

const LAMMPS_GROUP: &str = "[[particles]]
builder = \"lammps_data\"
file = \"data/chains.data\"
atom_types = { 1 = \"end\", 2 = \"middle\" }
bond_types = { 1 = \"fene\" }
angle_types = { 1 = \"bend\" }
";

/// The same structure written out: ids in order, atom 1 unwrapped by its z image (z - 40,
/// x - the tilt 8).
const STRUCTURE_GROUP: &str = "[[particles]]
builder = \"structure\"
positions = [[10.0, 10.0, -2.0], [10.5, 10.0, 1.0], [11.0, 10.0, 4.0], [11.5, 10.0, 7.0],
             [25.0, 20.0, 20.0], [28.0, 20.0, 20.0], [31.0, 20.0, 20.0], [34.0, 20.0, 20.0]]
species = [\"end\", \"middle\", \"middle\", \"end\", \"end\", \"middle\", \"middle\", \"end\"]
bonds = { fene = [[0, 1], [1, 2], [2, 3], [4, 5], [5, 6], [6, 7]] }
angles = { bend = [[0, 1, 2], [1, 2, 3], [4, 5, 6], [5, 6, 7]] }
cell = [40.0, 40.0, 40.0]
xz_tilt = 8.0
";

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_lammps_data_file_is_the_structure_it_holds() {
    let d = tmpdir("structures-lammps");
    write(&d, "cases/data/chains.data", DATA);
    let from_file = write(&d, "cases/from-file.toml", &(head(10) + LAMMPS_GROUP));
    let written = write(&d, "cases/written.toml", &(head(10) + STRUCTURE_GROUP));
    // run from another directory: the data file is found relative to the case file
    for (case, out) in [(&from_file, "a"), (&written, "b")] {
        let o = selm()
            .current_dir(&d)
            .args(["run"])
            .arg(case)
            .args(["--out", out])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
    }
    for f in ["thermo.csv", "trajectory.xyz", "stress.csv"] {
        assert_eq!(
            std::fs::read(d.join("a").join(f)).unwrap(),
            std::fs::read(d.join("b").join(f)).unwrap(),
            "{f}"
        );
    }
    let header = csv_rows(&d.join("a/stress.csv"))[0].clone();
    assert!(header.contains("ev") && header.contains("fene") && header.contains("bend"));
    // the identity follows the file's bytes
    let h1 = summary(&d.join("a"))["case_hash"].clone();
    write(
        &d,
        "cases/data/chains.data",
        &DATA.replace("34.0 20.0 20.0", "34.5 20.0 20.0"),
    );
    let o = selm()
        .current_dir(&d)
        .args(["run"])
        .arg(&from_file)
        .args(["--out", "c"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_ne!(summary(&d.join("c"))["case_hash"], h1);
}

#[test]
fn structure_files_are_checked_against_the_case() {
    let d = tmpdir("structures-bad");
    write(&d, "data/chains.data", DATA);
    let run = |name: &str, case: String| {
        let p = write(&d, name, &case);
        let o = selm().args(["run", "--dry-run"]).arg(&p).output().unwrap();
        assert!(!o.status.success());
        text(&o)
    };
    // the box is not the mesh's cell: both sizes named
    let m = run("box.toml", head(12) + LAMMPS_GROUP);
    assert!(
        m.contains("particles[0].cell")
            && m.contains("[40.0, 40.0, 40.0]")
            && m.contains("[48.0, 48.0, 48.0]"),
        "{m}"
    );
    // a missing file, a type without a mapping, an unknown key
    let m = run(
        "missing.toml",
        head(10) + &LAMMPS_GROUP.replace("chains.data", "none.data"),
    );
    assert!(
        m.contains("particles[0].file: cannot read") && m.contains("none.data"),
        "{m}"
    );
    let m = run(
        "unmapped.toml",
        head(10) + &LAMMPS_GROUP.replace(", 2 = \"middle\"", ""),
    );
    assert!(
        m.contains("chains.data:23: atom type 2 has no entry in particles[0].atom_types"),
        "{m}"
    );
    let m = run("key.toml", head(10) + LAMMPS_GROUP + "colour = \"red\"\n");
    assert!(m.contains("particles[0].colour: unknown field"), "{m}");
}

#[test]
fn an_xyz_file_gives_positions_and_species() {
    let d = tmpdir("structures-xyz");
    write(
        &d,
        "beads.xyz",
        "3\nLattice=\"40 0 0 0 40 0 0 0 40\" Properties=species:S:1:pos:R:3\nA 5 5 5\nB 15 5 5\nA 25 25 25\n",
    );
    let case = head(10).replace("[pairs.ev.species.end]", "[pairs.ev.species.big]")
        + "[[particles]]\nbuilder = \"xyz\"\nfile = \"beads.xyz\"\nelements = { B = \"big\" }\n";
    let p = write(&d, "case.toml", &case);
    let o = selm()
        .args(["run"])
        .arg(&p)
        .arg("--out")
        .arg(d.join("out"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let xyz = std::fs::read_to_string(d.join("out/trajectory.xyz")).unwrap();
    assert!(xyz.starts_with("3\n"), "{xyz}");
}

/// The particle snapshot draws the bonds, not the neighbours a pair term finds: the
/// Kremer-Grest chains' 760 FENE bonds are its lines while WCA pairs are within reach
/// (the excluded-volume stress is not zero).
#[test]
fn snapshots_draw_bonds_not_pair_neighbours() {
    let d = tmpdir("structures-vtp");
    let o = selm()
        .arg("run")
        .arg(repo().join("examples/kremer-grest-shear.toml"))
        .args([
            "--set",
            "integrator.steps=20",
            "--set",
            "output.snapshot_every=20",
        ])
        .args(["--set", "output.stress_every=20", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let (head, rows) = csv_table(&d.join("stress.csv"));
    let ev = rows.last().unwrap()[col(&head, "excluded_volume_xx")];
    assert!(
        ev != 0.0,
        "no WCA pair within reach: the test would not tell"
    );
    let vtp = std::fs::read(d.join("particles-0000000020.vtp")).unwrap();
    let text_of = String::from_utf8_lossy(&vtp);
    assert!(
        text_of.contains("NumberOfLines=\"760\""),
        "{}",
        &text_of[..text_of.find("<PointData").unwrap_or(400)]
    );
}
