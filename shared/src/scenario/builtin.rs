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
    // Scenario families for `swarmhunt batch`: a ladder of difficulty.
    (
        "clutter-static",
        include_str!("../../../launch/scenarios/clutter-static.toml"),
    ),
    (
        "clutter-move03",
        include_str!("../../../launch/scenarios/clutter-move03.toml"),
    ),
    (
        "clutter-move05",
        include_str!("../../../launch/scenarios/clutter-move05.toml"),
    ),
    (
        "clutter-move08",
        include_str!("../../../launch/scenarios/clutter-move08.toml"),
    ),
    (
        "clutter-dense",
        include_str!("../../../launch/scenarios/clutter-dense.toml"),
    ),
    (
        "clutter-fence",
        include_str!("../../../launch/scenarios/clutter-fence.toml"),
    ),
    (
        "target-fast",
        include_str!("../../../launch/scenarios/target-fast.toml"),
    ),
    (
        "team-4",
        include_str!("../../../launch/scenarios/team-4.toml"),
    ),
    (
        "team-6",
        include_str!("../../../launch/scenarios/team-6.toml"),
    ),
    (
        "team-8",
        include_str!("../../../launch/scenarios/team-8.toml"),
    ),
    (
        "team-12",
        include_str!("../../../launch/scenarios/team-12.toml"),
    ),
    (
        "team-20",
        include_str!("../../../launch/scenarios/team-20.toml"),
    ),
    // Families under uncertainty: onboard sensing, a poor radio, wind, an evader among walkers.
    (
        "noisy-clutter",
        include_str!("../../../launch/scenarios/noisy-clutter.toml"),
    ),
    (
        "lossy-team",
        include_str!("../../../launch/scenarios/lossy-team.toml"),
    ),
    (
        "windy-clutter",
        include_str!("../../../launch/scenarios/windy-clutter.toml"),
    ),
    (
        "evader-walkers",
        include_str!("../../../launch/scenarios/evader-walkers.toml"),
    ),
];

/// The TOML text of a built-in scenario.
pub fn builtin(name: &str) -> Option<&'static str> {
    BUILTIN.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

#[cfg(test)]
mod tests {
    /// The stress families beside the built-in ones (`launch/scenarios/stress/`) stay valid
    /// scenario files as the schema changes.
    #[test]
    fn the_stress_families_are_valid_scenarios() {
        let dir =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch/scenarios/stress");
        let mut files: Vec<_> = std::fs::read_dir(&dir)
            .expect("launch/scenarios/stress")
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        files.sort();
        assert!(files.len() >= 5, "{files:?}");
        for f in files {
            let path = f.to_str().expect("utf-8");
            let cfg = super::super::load(path).unwrap_or_else(|e| panic!("{e}"));
            assert!(cfg.name.starts_with("stress-"), "{path}: {}", cfg.name);
        }
    }
}
