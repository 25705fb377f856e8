//! Every paper case file parses to the paper's values, and broken case files are rejected
//! with the key and line named.

use fluidbed_sim::case::Shape;
use fluidbed_sim::case_file::{load_case, parse_case};
use std::path::Path;

#[test]
fn every_paper_case_file_loads() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/cases");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let c = load_case(&path, &[]).unwrap_or_else(|e| panic!("{e}"));
            assert!(c.particles.count > 0);
            n += 1;
        }
    }
    // 12 Table 3 cases, 9 Table 4 density cases not already in Table 3, and default.toml.
    assert_eq!(n, 22);
    let c = load_case(&dir.join("trio200_u0.137.toml"), &[]).unwrap();
    assert_eq!((c.particles.shape, c.particles.count), (Shape::Trio, 200));
    assert_eq!(c.fluid.superficial_velocity_m_s, 0.137);
    assert_eq!(c.particles.youngs_modulus_pa, 71e9);
    let k = load_case(&dir.join("duo150_rho1.19_u0.137.toml"), &[]).unwrap();
    assert_eq!(k.particles.density, 1190.0);
}

/// (case text, key that must be named, line that must be named, words the message must hold)
const BROKEN: &[(&str, &str, Option<usize>, &str)] = &[
    (
        "[particles]\ndensity = -2760\n",
        "particles.density",
        Some(2),
        "positive",
    ),
    (
        "[particles]\ndensty = 2500\n",
        "particles.densty",
        Some(2),
        "did you mean `density`",
    ),
    (
        "[pipe]\ndiameter = 0.03\n",
        "pipe.diameter",
        Some(2),
        "did you mean `diameter_m`",
    ),
    (
        "[partikles]\ncount = 3\n",
        "partikles",
        Some(1),
        "did you mean `particles`",
    ),
    (
        "[time]\ndem_dt_s = 1e-5\n",
        "time.dem_dt_s",
        Some(2),
        "tenth of the Hertz contact time",
    ),
    (
        "[particles]\ncount = 100000\n",
        "particles.count",
        Some(2),
        "do not fit in the pipe",
    ),
    (
        "[particles]\nshape = \"quad\"\n",
        "particles.shape",
        Some(2),
        "unknown variant",
    ),
    (
        "[particles]\ncount = \"many\"\n",
        "particles.count",
        Some(2),
        "invalid type",
    ),
    (
        "[particles]\nrestitution = 1.5\n",
        "particles.restitution",
        Some(2),
        "(0, 1]",
    ),
    (
        "[particles]\npoisson = 0.7\n",
        "particles.poisson",
        Some(2),
        "(−1, 0.5)",
    ),
    (
        "[fluid]\nviscosity = 0\n",
        "fluid.viscosity",
        Some(2),
        "positive",
    ),
    ("pipe = 3\n", "pipe", Some(1), "expected a section"),
];

#[test]
fn broken_case_files_name_the_key_and_line() {
    for (text, key, line, words) in BROKEN {
        let e = parse_case(text, "broken.toml", &[]).expect_err(text);
        assert_eq!(e.key.as_deref(), Some(*key), "{text}: {e}");
        assert_eq!(e.line, *line, "{text}: {e}");
        assert!(e.to_string().contains(words), "{text}: {e}");
        assert!(e.to_string().starts_with("broken.toml:"), "{e}");
    }
    // Not TOML at all: the line of the syntax error.
    let e = parse_case("[pipe]\nlength_m = = 3\n", "bad.toml", &[]).unwrap_err();
    assert_eq!(e.line, Some(2), "{e}");
}

#[test]
fn overrides_are_checked_like_the_file() {
    let e = parse_case("", "c.toml", &["particles.cont=3".into()]).unwrap_err();
    assert!(e.to_string().contains("did you mean `count`"), "{e}");
    let e = parse_case("", "c.toml", &["particles.density=-1".into()]).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("particles.density"));
    let e = parse_case("", "c.toml", &["particles".into()]).unwrap_err();
    assert!(e.to_string().contains("KEY.PATH=VALUE"), "{e}");
}
