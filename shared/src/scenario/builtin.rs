//! Scenarios compiled into every binary; the same files live in `launch/scenarios/`.

/// (name, TOML text) of every built-in scenario.
pub const BUILTIN: &[(&str, &str)] = &[
    (
        "scenario1",
        include_str!("../../../launch/scenarios/scenario1.toml"),
    ),
    (
        "scenario2",
        include_str!("../../../launch/scenarios/scenario2.toml"),
    ),
    (
        "fig21",
        include_str!("../../../launch/scenarios/fig21.toml"),
    ),
    (
        "ring6",
        include_str!("../../../launch/scenarios/ring6.toml"),
    ),
    (
        "crossing",
        include_str!("../../../launch/scenarios/crossing.toml"),
    ),
];

/// The TOML text of a built-in scenario.
pub fn builtin(name: &str) -> Option<&'static str> {
    BUILTIN.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}
