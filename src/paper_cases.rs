//! The paper's case files, embedded so `reproduce` runs anywhere (`data/cases/*.toml`).

/// (name, TOML text) of every paper case: Table 3 (`{shape}{n}_u{U}`) and the density
/// variations of Table 4 (`{shape}{n}_rho{ρp/ρf}_u0.137`).
pub const PAPER_CASES: &[(&str, &str)] = &[
    (
        "duo150_rho1.19_u0.137",
        include_str!("../data/cases/duo150_rho1.19_u0.137.toml"),
    ),
    (
        "duo150_rho2.50_u0.137",
        include_str!("../data/cases/duo150_rho2.50_u0.137.toml"),
    ),
    (
        "duo150_u0.137",
        include_str!("../data/cases/duo150_u0.137.toml"),
    ),
    (
        "duo150_u0.165",
        include_str!("../data/cases/duo150_u0.165.toml"),
    ),
    (
        "duo150_u0.192",
        include_str!("../data/cases/duo150_u0.192.toml"),
    ),
    (
        "duo300_rho1.19_u0.137",
        include_str!("../data/cases/duo300_rho1.19_u0.137.toml"),
    ),
    (
        "duo300_rho2.50_u0.137",
        include_str!("../data/cases/duo300_rho2.50_u0.137.toml"),
    ),
    (
        "duo300_u0.137",
        include_str!("../data/cases/duo300_u0.137.toml"),
    ),
    (
        "duo300_u0.165",
        include_str!("../data/cases/duo300_u0.165.toml"),
    ),
    (
        "duo300_u0.192",
        include_str!("../data/cases/duo300_u0.192.toml"),
    ),
    (
        "trio100_rho1.19_u0.137",
        include_str!("../data/cases/trio100_rho1.19_u0.137.toml"),
    ),
    (
        "trio100_rho2.50_u0.137",
        include_str!("../data/cases/trio100_rho2.50_u0.137.toml"),
    ),
    (
        "trio100_u0.137",
        include_str!("../data/cases/trio100_u0.137.toml"),
    ),
    (
        "trio100_u0.165",
        include_str!("../data/cases/trio100_u0.165.toml"),
    ),
    (
        "trio100_u0.192",
        include_str!("../data/cases/trio100_u0.192.toml"),
    ),
    (
        "trio200_rho1.19_u0.137",
        include_str!("../data/cases/trio200_rho1.19_u0.137.toml"),
    ),
    (
        "trio200_rho2.50_u0.137",
        include_str!("../data/cases/trio200_rho2.50_u0.137.toml"),
    ),
    (
        "trio200_u0.137",
        include_str!("../data/cases/trio200_u0.137.toml"),
    ),
    (
        "trio200_u0.165",
        include_str!("../data/cases/trio200_u0.165.toml"),
    ),
    (
        "trio200_u0.192",
        include_str!("../data/cases/trio200_u0.192.toml"),
    ),
    (
        "trio300_rho2.76_u0.137",
        include_str!("../data/cases/trio300_rho2.76_u0.137.toml"),
    ),
];

/// The TOML text of the paper case `name`.
pub fn paper_case(name: &str) -> Option<&'static str> {
    PAPER_CASES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
}

/// Names of the Table 3 cases (the default matrix of `reproduce`).
pub fn table3_cases() -> Vec<&'static str> {
    PAPER_CASES
        .iter()
        .map(|(n, _)| *n)
        .filter(|n| !n.contains("_rho"))
        .collect()
}
