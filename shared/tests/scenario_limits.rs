//! The limits on settings that are valid but would make a run effectively endless
//! (`swarmhunt_shared::scenario::MAX_*`): each is accepted at the limit and refused just past it,
//! with one line naming the key.

use swarmhunt_shared::scenario::{
    self, MAX_DURATION_S, MAX_HORIZON_S, MAX_OBSTACLES, MAX_PHYSICS_STEPS, MAX_PLAN_COST,
};

/// `scenario1` without its obstacle, in wide bounds (room for many obstacles), plus `extra`.
fn scenario(top: &str, extra: &str) -> String {
    format!(
        "name = \"limits\"\n{top}\n\
         bounds = {{ min = [-1000.0, -1000.0, 0.0], max = [1000.0, 1000.0, 12.0] }}\n\
         [[hunters]]\nstart = [6.0, 6.0, 5.0]\n[[hunters]]\nstart = [-6.0, 6.0, 5.0]\n\
         [[hunters]]\nstart = [-6.0, -6.0, 5.0]\n[[hunters]]\nstart = [6.0, -6.0, 5.0]\n\
         [target]\nstart = [2.0, 0.0, 5.0]\n\
         behaviour = {{ kind = \"circle\", center = [0.0, 0.0, 5.0], radius_m = 2.0, speed_mps = 0.1 }}\n\
         {extra}\n"
    )
}

#[track_caller]
fn accepted(text: &str) {
    if let Err(e) = scenario::parse(text, "limits.toml") {
        panic!("must be accepted: {e}");
    }
}

/// Rejected with one line whose key is `key` and whose reason says `says`.
#[track_caller]
fn rejected(text: &str, key: &str, says: &str) {
    let e = scenario::parse(text, "limits.toml").expect_err("must be rejected");
    let line = e.to_string();
    assert!(!line.contains('\n'), "{line:?}");
    assert_eq!(e.key, key, "{line}");
    assert!(e.reason.contains(says), "{line}");
}

/// `n` cylinders on a 2 m grid well away from the starts.
fn cylinders(n: usize) -> String {
    (0..n)
        .map(|i| {
            let (x, y) = (-990.0 + 2.0 * (i % 900) as f64, 100.0 + 2.0 * (i / 900) as f64);
            format!("[[obstacles]]\nkind = \"cylinder\"\ncenter = [{x}, {y}]\nradius_m = 0.3\nheight_m = 5.0\n")
        })
        .collect()
}

#[test]
fn obstacles_are_capped() {
    accepted(&scenario("", &cylinders(MAX_OBSTACLES)));
    rejected(
        &scenario("", &cylinders(MAX_OBSTACLES + 1)),
        "obstacles",
        &format!("at most {MAX_OBSTACLES} obstacles"),
    );
}

#[test]
fn random_obstacles_are_capped_before_any_is_placed() {
    let random = |count: usize| {
        format!("[random_obstacles]\ncount = {count}\nkind = \"cylinder\"\nradius_m = 0.3\n")
    };
    // Three explicit ones leave room for MAX - 3 random ones.
    let explicit = cylinders(3);
    rejected(
        &scenario("", &format!("{explicit}{}", random(MAX_OBSTACLES - 2))),
        "random_obstacles.count",
        &format!("at most {MAX_OBSTACLES} obstacles in all (obstacles has 3)"),
    );
    // 150 000 are refused at once (placing them would run 10 000 attempts first).
    let started = std::time::Instant::now();
    rejected(
        &scenario("", &random(150_000)),
        "random_obstacles.count",
        "at most",
    );
    assert!(
        started.elapsed().as_secs_f64() < 1.0,
        "{:?}",
        started.elapsed()
    );
    // A range counts by its top.
    rejected(
        &scenario("", &random(0).replace("count = 0", "count = [10, 20000]")),
        "random_obstacles.count",
        "got up to 20000",
    );
    accepted(&scenario("", &format!("{explicit}{}", random(500))));
}

#[test]
fn duration_is_capped_at_a_day() {
    accepted(&scenario(&format!("duration_s = {MAX_DURATION_S:.1}"), ""));
    rejected(
        &scenario(&format!("duration_s = {:.1}", MAX_DURATION_S + 0.1), ""),
        "duration_s",
        "at most 86400 s",
    );
}

#[test]
fn physics_steps_per_run_are_capped() {
    // A day at the default 2 ms step is under the cap; at 0.5 ms it is 172.8 million steps.
    accepted(&scenario("duration_s = 86400.0", ""));
    // At a 0.2 ms step the cap is 20 000 s.
    let at_cap_s = MAX_PHYSICS_STEPS * 0.0002;
    accepted(&scenario(
        &format!("duration_s = {:.1}\nphysics_dt_s = 0.0002", at_cap_s - 1.0),
        "",
    ));
    rejected(
        &scenario(
            &format!("duration_s = {:.1}\nphysics_dt_s = 0.0002", at_cap_s + 1.0),
            "",
        ),
        "physics_dt_s",
        "physics steps in the run",
    );
    rejected(
        &scenario("duration_s = 86400.0\nphysics_dt_s = 0.0005", ""),
        "physics_dt_s",
        "duration_s / physics_dt_s = 172800000",
    );
}

#[test]
fn planning_cost_is_capped() {
    let planner = |p: usize, i: usize, s: usize| {
        format!("[planner]\nparticles = {p}\niterations = {i}\nsegments = {s}\n")
    };
    assert_eq!(100 * 100 * 100, MAX_PLAN_COST);
    accepted(&scenario("", &planner(100, 100, 100)));
    accepted(&scenario("", &planner(1000, 1000, 1)));
    rejected(
        &scenario("", &planner(100, 100, 101)),
        "planner",
        "planner.particles × planner.iterations × planner.segments must be at most 1000000",
    );
    // Every count at its own former limit: a single plan would take minutes.
    rejected(
        &scenario("", &planner(1000, 1000, 1000)),
        "planner",
        "= 1000000000",
    );
    // Each count past its own limit names its own key.
    for (key, text) in [
        ("planner.particles", planner(1001, 1, 1)),
        ("planner.iterations", planner(1, 1001, 1)),
        ("planner.segments", planner(1, 1, 1001)),
        ("planner.n_inter", "[planner]\nn_inter = 33\n".to_string()),
    ] {
        rejected(&scenario("", &text), key, "at most");
    }
}

#[test]
fn look_ahead_horizons_are_capped() {
    for (key, section, field) in [
        (
            "avoidance.dodge_horizon_s",
            "[avoidance]",
            "dodge_horizon_s",
        ),
        (
            "planner.obstacle_horizon_s",
            "[planner]",
            "obstacle_horizon_s",
        ),
    ] {
        accepted(&scenario(
            "",
            &format!("{section}\n{field} = {MAX_HORIZON_S:.1}"),
        ));
        rejected(
            &scenario("", &format!("{section}\n{field} = 60.5")),
            key,
            "at most 60 s, got 60.5",
        );
        // The dodge samples its horizon every 0.1 s: 1e300 s would never end.
        rejected(
            &scenario("", &format!("{section}\n{field} = 1e300")),
            key,
            "at most",
        );
    }
}
