//! Hostile structure files (`builder = "lammps_data"` and `"xyz"`): truncated files, header
//! counts far beyond the body (10^12 atoms, counts past u64), non-numeric and non-finite
//! fields, duplicate and missing ids, images of 10^18 and 10^300, Windows line ends, a UTF-8
//! byte-order mark, bytes that are not UTF-8, binary junk with terminal escape sequences.
//! Each is read or refused with one message that names the file and, where there is one, the
//! line, quotes at most a few tens of its characters with non-printable ones escaped, and
//! never panics nor lets a header count size an allocation (10^12 atoms would abort the
//! process). The README's test command runs the classes; tier 2 (`long_fuzz`, ignored) runs
//! random mutations of both formats for SELM_FUZZ_SECONDS and reports the cases run, how
//! many were refused, and the slowest call.

use selm_io::case::files::{read_structures, QUOTED};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Two chains in a tilted box, with bonds and an angle (the reader's unit tests read it too).
const DATA: &str = include_str!("data/two-chains.data");

const XYZ: &str = "3
Lattice=\"30 0 0 0 20 0 0 0 30\" Properties=species:S:1:pos:R:3 Time=0
C 1.0 2.0 3.0
C 4.0 5.0 6.0
O 7.0 8.0 9.0
";

fn scratch(label: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("selm-hostile-{label}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Reads `bytes` as the file of a group of `builder`; the positions read, or the message.
fn read(dir: &Path, builder: &str, bytes: &[u8]) -> Result<Vec<[f64; 3]>, String> {
    let (name, keys) = if builder == "xyz" {
        ("s.xyz", "")
    } else {
        (
            "s.data",
            "atom_types = { 1 = \"bead\", 2 = \"end\" }\nbond_types = { 1 = \"fene\" }\n\
             angle_types = { 1 = \"bend\" }\n",
        )
    };
    std::fs::write(dir.join(name), bytes).unwrap();
    let table: toml::Table =
        format!("[[particles]]\nbuilder = \"{builder}\"\nfile = \"{name}\"\n{keys}")
            .parse()
            .unwrap();
    let mut tree = toml::Value::Table(table);
    read_structures(&mut tree, Some(dir))
        .map(|_| {
            tree["particles"][0]["positions"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| {
                    let v: Vec<f64> = p
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|x| x.as_float().unwrap())
                        .collect();
                    [v[0], v[1], v[2]]
                })
                .collect()
        })
        .map_err(|e| e.to_string())
}

/// A refusal as promised: one line, printable, naming the file (and `line`, when given),
/// no longer than the path, the longest fixed text and a bounded quote.
fn assert_refusal(m: &str, dir: &Path, builder: &str, line: Option<usize>, says: &str) {
    let file = dir.join(if builder == "xyz" { "s.xyz" } else { "s.data" });
    let file = file.display().to_string();
    assert!(m.contains(&file), "the file is not named: {m}");
    if let Some(l) = line {
        assert!(m.contains(&format!("{file}:{l}:")), "not line {l}: {m}");
    }
    assert!(m.contains(says), "does not say \"{says}\": {m}");
    assert!(
        !m.chars().any(|c| c.is_control()),
        "a raw control character: {m:?}"
    );
    assert!(
        m.chars().count() <= file.len() + 300 + 2 * QUOTED,
        "too long ({} characters): {m}",
        m.chars().count()
    );
}

#[test]
fn hostile_lammps_data_files_are_refused_with_one_message() {
    let d = scratch("lammps");
    let good = read(&d, "lammps_data", DATA.as_bytes()).unwrap();
    assert_eq!(good.len(), 4);
    let refuse = |text: String, line: Option<usize>, says: &str| {
        let m = read(&d, "lammps_data", text.as_bytes()).expect_err(&text);
        assert_refusal(&m, &d, "lammps_data", line, says);
    };
    // counts in the header far larger than the body: read up to the body's end, no more
    refuse(
        DATA.replace("4 atoms", "4000 atoms"),
        Some(26),
        "the Atoms section ends after 4 of its 4000 lines",
    );
    refuse(
        DATA.replace("4 atoms", "1000000000000 atoms"),
        Some(26),
        "ends after 4 of its 1000000000000 lines",
    );
    refuse(
        DATA.replace("3 bonds", "1000000000000 bonds"),
        Some(32),
        "the Bonds section ends after 3 of its 1000000000000 lines",
    );
    refuse(
        DATA.replace("4 atoms", "99999999999999999999999 atoms"),
        Some(3),
        "is not a number (a count)",
    );
    // non-numeric and non-finite fields
    refuse(
        DATA.replace("29.0 10.0 24.0", "29.0 ten 24.0"),
        Some(22),
        "\"ten\" is not a number (a coordinate)",
    );
    refuse(
        DATA.replace("29.0 10.0 24.0", "29.0 nan 24.0"),
        Some(22),
        "\"nan\" is not a finite number (a coordinate)",
    );
    refuse(
        DATA.replace("0.0 30.0 xlo", "0.0 inf xlo"),
        Some(10),
        "\"inf\" is not a finite number (a box bound)",
    );
    // a number of 300 digits in a message would be no message (found by the long fuzz)
    refuse(
        DATA.replace("0.0 6.0 0.0 xy", "1e300 6.0 0.0 xy"),
        None,
        "the box has xy = 1e300 and yz = 0: only an xz tilt",
    );
    // duplicate and missing ids
    refuse(
        DATA.replace("4 2 2 15.0", "3 2 2 15.0"),
        None,
        "atom id 3 appears twice",
    );
    refuse(
        DATA.replace("3 1 3 4\n", "3 1 3 7\n"),
        Some(31),
        "bond 3 refers to atom 7, which the Atoms section does not have",
    );
    // images of 10^300 are no integers; 10^18 is read (the case's build refuses the
    // position: tests/hostile below and the core's far_position)
    refuse(
        DATA.replace("-4.0 0 0 1", "-4.0 0 0 1e300"),
        Some(23),
        "\"1e300\" is not a number (an image flag)",
    );
    let far = read(
        &d,
        "lammps_data",
        DATA.replace("-4.0 0 0 1", "-4.0 0 0 1000000000000000000")
            .as_bytes(),
    )
    .unwrap();
    assert!(far[0][2] > 1e19, "{far:?}");
    // Windows line ends and a byte-order mark: the same structure
    assert_eq!(
        read(&d, "lammps_data", DATA.replace('\n', "\r\n").as_bytes()).unwrap(),
        good
    );
    assert_eq!(
        read(&d, "lammps_data", format!("\u{feff}{DATA}").as_bytes()).unwrap(),
        good
    );
    // a long line, terminal escapes, bytes that are not UTF-8: quoted short and escaped
    let long = format!("{} atoms junk\n", "7".repeat(100_000));
    refuse(
        DATA.replace("4 atoms\n", &long),
        Some(3),
        "is not a header line",
    );
    refuse(
        DATA.replace("0.0 30.0 xlo", "0.0 \u{1b}[2J\u{1b}]0;pwned\u{7} xlo"),
        Some(10),
        "is not a number (a box bound)",
    );
    let mut bytes = DATA.as_bytes().to_vec();
    let at = DATA.find("4 atoms").unwrap();
    bytes.splice(at..at + 1, [0xff, 0xfe, 0x00, 0x9b]);
    let m = read(&d, "lammps_data", &bytes).unwrap_err();
    assert_refusal(&m, &d, "lammps_data", Some(3), "is not a number (a count)");
    // truncated at every line and at many bytes: read or refused, never a panic
    for cut in (0..DATA.len()).step_by(7) {
        if let Err(m) = read(&d, "lammps_data", &DATA.as_bytes()[..cut]) {
            assert_refusal(&m, &d, "lammps_data", None, "");
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn hostile_xyz_files_are_refused_with_one_message() {
    let d = scratch("xyz");
    let good = read(&d, "xyz", XYZ.as_bytes()).unwrap();
    assert_eq!(good.len(), 3);
    let refuse = |text: String, line: Option<usize>, says: &str| {
        let m = read(&d, "xyz", text.as_bytes()).expect_err(&text);
        assert_refusal(&m, &d, "xyz", line, says);
    };
    refuse(
        XYZ.replacen('3', "1000000000000", 1),
        None,
        "frame 0 ends after 3 of its 1000000000000 atoms",
    );
    refuse(
        XYZ.replacen('3', "99999999999999999999999", 1),
        Some(1),
        "is not a number (the atom count)",
    );
    refuse(
        XYZ.replace("4.0 5.0", "4.0 nan"),
        Some(4),
        "\"nan\" is not a finite number (a coordinate)",
    );
    refuse(
        XYZ.replace("4.0 5.0", "4.0 1e400"),
        Some(4),
        "\"1e400\" is not a finite number (a coordinate)",
    );
    refuse(
        XYZ.replace("pos:R:3", "pos:R:18446744073709551615"),
        Some(2),
        "Properties: the column `pos` is 18446744073709551615 wide",
    );
    refuse(
        XYZ.replace("C 4.0", "C 4.0\u{1b}[31m\u{0}"),
        Some(4),
        "is not a number (a coordinate)",
    );
    assert_eq!(
        read(&d, "xyz", XYZ.replace('\n', "\r\n").as_bytes()).unwrap(),
        good
    );
    assert_eq!(
        read(&d, "xyz", format!("\u{feff}{XYZ}").as_bytes()).unwrap(),
        good
    );
    for cut in 0..XYZ.len() {
        if let Err(m) = read(&d, "xyz", &XYZ.as_bytes()[..cut]) {
            assert_refusal(&m, &d, "xyz", None, "");
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// xorshift64*: the mutations' random numbers (fixed seeds: reproducible).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// A hostile variant of `base`: a few mutations (truncation, a word replaced by a hostile
/// one, lines duplicated or dropped, bytes flipped, line ends changed).
fn mutate(base: &str, rng: &mut Rng) -> Vec<u8> {
    const WORDS: [&str; 14] = [
        "1e300",
        "-1",
        "nan",
        "inf",
        "1000000000000",
        "99999999999999999999999",
        "0",
        "",
        "\u{0}\u{1b}[31m",
        "\u{feff}",
        "é",
        "18446744073709551615",
        "-9223372036854775808",
        "pos:R:3000000",
    ];
    let mut lines: Vec<String> = base.lines().map(str::to_string).collect();
    for _ in 0..1 + rng.below(4) {
        match rng.below(5) {
            0 if !lines.is_empty() => {
                let i = rng.below(lines.len());
                let mut words: Vec<String> = lines[i].split(' ').map(str::to_string).collect();
                let w = rng.below(words.len());
                words[w] = WORDS[rng.below(WORDS.len())].to_string();
                lines[i] = words.join(" ");
            }
            1 if !lines.is_empty() => {
                let i = rng.below(lines.len());
                let l = lines[i].clone();
                lines.insert(i, l);
            }
            2 if !lines.is_empty() => {
                lines.remove(rng.below(lines.len()));
            }
            _ => {}
        }
    }
    let mut bytes = lines
        .join(if rng.below(4) == 0 { "\r\n" } else { "\n" })
        .into_bytes();
    if rng.below(3) == 0 && !bytes.is_empty() {
        let i = rng.below(bytes.len());
        bytes[i] = rng.next() as u8;
    }
    if rng.below(3) == 0 {
        bytes.truncate(rng.below(bytes.len() + 1));
    }
    bytes
}

/// Random mutations of both formats for SELM_FUZZ_SECONDS (default 60): none panics, every
/// refusal is one bounded printable message naming the file; the counts and the slowest
/// call are reported.
#[test]
#[ignore = "tier 2 (.ci/tier2): the long fuzz run of the structure readers"]
fn long_fuzz() {
    let secs: u64 = std::env::var("SELM_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    let d = scratch("fuzz");
    let start = Instant::now();
    let mut rng = Rng(0x5e1f_da7a);
    let (mut cases, mut refused) = (0u64, 0u64);
    let mut slowest = (Duration::ZERO, String::new());
    while start.elapsed() < Duration::from_secs(secs) {
        let (builder, base) = if cases % 2 == 0 {
            ("lammps_data", DATA)
        } else {
            ("xyz", XYZ)
        };
        let bytes = mutate(base, &mut rng);
        let t0 = Instant::now();
        let r = std::panic::catch_unwind(|| read(&d, builder, &bytes));
        let took = t0.elapsed();
        match r {
            Ok(Ok(_)) => {}
            Ok(Err(m)) => {
                refused += 1;
                assert_refusal(&m, &d, builder, None, "");
            }
            Err(_) => {
                std::fs::write("fuzz-structure-failure", &bytes).unwrap();
                panic!(
                    "case {cases} ({builder}) panicked; input written to fuzz-structure-failure"
                );
            }
        }
        if took > slowest.0 {
            slowest = (took, builder.to_string());
        }
        cases += 1;
    }
    eprintln!(
        "structure fuzz: {cases} cases in {:.0} s, {refused} refused, {} read, none crashed; \
         slowest call {:.3} ms ({})",
        start.elapsed().as_secs_f64(),
        cases - refused,
        slowest.0.as_secs_f64() * 1e3,
        slowest.1
    );
    assert!(cases > 100, "only {cases} cases");
    let _ = std::fs::remove_dir_all(&d);
}

/// A position that reading keeps (an image of 10^18 is an integer) but no run can: the case's
/// build refuses it, naming the particle and the fix, before anything is allocated for it.
#[test]
fn a_position_far_outside_the_cell_is_refused_by_the_build() {
    let d = scratch("far");
    let data = DATA.split("\nAngles").next().unwrap().to_string();
    let data = data
        .replace("1 angles\n", "")
        .replace("1 angle types\n", "")
        .replace("0.0 6.0 0.0 xy xz yz\n", "")
        .replace("0.0 30.0 xlo", "0.0 80.0 xlo")
        .replace("0.0 20.0 ylo", "0.0 80.0 ylo")
        .replace("-5.0 25.0 zlo", "-5.0 75.0 zlo");
    let case = "version = 1\nseed = 1\n[mesh]\ncells = [8, 8, 8]\nspacing = 10.0\n\
                [integrator]\ndt = 1.0\nsteps = 1\n\
                [bonds.spring]\ntype = \"harmonic\"\nstiffness = 1.0e3\n\
                [[particles]]\nbuilder = \"lammps_data\"\nfile = \"s.data\"\n\
                atom_types = { 1 = \"bead\", 2 = \"end\" }\nbond_types = { 1 = \"spring\" }\n";
    let build = |data: &str| {
        std::fs::write(d.join("s.data"), data).unwrap();
        selm_io::case::parse_at(case, &[], &d)
            .and_then(|c| selm_io::case::build_within(&c, None, 1).map(|_| ()))
            .map_err(|e| e.to_string())
    };
    build(&data).unwrap();
    let m = build(&data.replace("-4.0 0 0 1", "-4.0 0 0 1000000000000000000")).unwrap_err();
    assert!(
        m.contains("the initial position of particle 0")
            && m.contains("cell lengths")
            && m.contains("check the image flags"),
        "{m}"
    );
    let _ = std::fs::remove_dir_all(&d);
}
