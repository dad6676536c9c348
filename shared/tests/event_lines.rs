//! One golden events.jsonl line per event kind the code writes today, built with the same
//! keys and value types as its producer (named above each) and written by the real
//! [`EventWriter`]. events.jsonl is a user-facing file: when the events become typed, each
//! line here must still come out byte for byte; a change is a format change, not a refactor.

use swarmhunt_shared::runfolder::{EVENTS_FILE, Event, EventWriter};

/// Writes `events` to a fresh events.jsonl and returns its lines.
fn written(events: &[Event]) -> Vec<String> {
    let dir = std::env::temp_dir().join(format!("swarmhunt-event-lines-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let _ = std::fs::remove_file(dir.join(EVENTS_FILE));
    let mut w = EventWriter::open(&dir).expect("events.jsonl");
    for e in events {
        w.write(e).expect("write");
    }
    let text = std::fs::read_to_string(dir.join(EVENTS_FILE)).expect("read");
    let _ = std::fs::remove_dir_all(&dir);
    assert!(text.ends_with('\n'), "every line ends with a newline");
    text.lines().map(str::to_string).collect()
}

/// `e` with the wall time its writer stamps.
fn at_wall(mut e: Event, wall_s: f64) -> Event {
    e.wall_s = wall_s;
    e
}

fn hunters(ids: &[usize]) -> Vec<String> {
    ids.iter()
        .map(|&i| swarmhunt_shared::AgentId::Hunter(i).to_string())
        .collect()
}

/// (producer, event as the producer builds it, golden line).
fn cases() -> Vec<(&'static str, Event, &'static str)> {
    vec![
        (
            "launch/src/engine.rs run_inproc",
            Event::new(0.0, "start")
                .with("transport", "inproc")
                .with("hunters", 4usize),
            r#"{"t":0.0,"wall_s":0.0,"event":"start","hunters":4,"transport":"inproc"}"#,
        ),
        (
            "launch/src/engine.rs run_inproc",
            Event::new(60.0, "end").with("captured", true),
            r#"{"t":60.0,"wall_s":0.25,"event":"end","captured":true}"#,
        ),
        (
            "launch/src/swarm.rs run_ipc",
            Event::new(0.0, "start")
                .with("transport", "ipc")
                .with("hunters", 4usize)
                .with("run_id", "sh-1234-5678".to_string()),
            r#"{"t":0.0,"wall_s":0.5,"event":"start","hunters":4,"run_id":"sh-1234-5678","transport":"ipc"}"#,
        ),
        (
            "launch/src/swarm.rs run_ipc",
            Event::new(59.9, "end").with("interrupted", false),
            r#"{"t":59.9,"wall_s":0.75,"event":"end","interrupted":false}"#,
        ),
        (
            "launch/src/swarm.rs supervise",
            Event::new(12.5, "kill")
                .with("agent", "hunter-2".to_string())
                .with("pid", 4321u32)
                .with("signal", "SIGKILL"),
            r#"{"t":12.5,"wall_s":1.0,"event":"kill","agent":"hunter-2","pid":4321,"signal":"SIGKILL"}"#,
        ),
        (
            "launch/src/swarm.rs supervise",
            Event::new(12.5, "exit")
                .with("agent", "coordinator".to_string())
                .with("pid", 4322u32)
                .with("status", "signal: 9 (SIGKILL)".to_string()),
            r#"{"t":12.5,"wall_s":1.25,"event":"exit","agent":"coordinator","pid":4322,"status":"signal: 9 (SIGKILL)"}"#,
        ),
        (
            "launch/src/swarm.rs supervise",
            Event::new(15.0, "respawn")
                .with("agent", "hunter-2".to_string())
                .with("pid", 4400u32),
            r#"{"t":15.0,"wall_s":1.5,"event":"respawn","agent":"hunter-2","pid":4400}"#,
        ),
        (
            "world/src/process.rs run",
            Event::new(0.0, "world_start").with("mode", "lockstep".to_string()),
            r#"{"t":0.0,"wall_s":1.75,"event":"world_start","mode":"lockstep"}"#,
        ),
        (
            "world/src/process.rs run",
            Event::new(7.2, "deadline_miss").with("missing", hunters(&[1, 3])),
            r#"{"t":7.2,"wall_s":2.0,"event":"deadline_miss","missing":["hunter-1","hunter-3"]}"#,
        ),
        (
            "world/src/process.rs run",
            Event::new(60.0, "world_end").with("interrupted", false),
            r#"{"t":60.0,"wall_s":2.25,"event":"world_end","interrupted":false}"#,
        ),
        (
            "world/src/process.rs lose",
            Event::new(12.5, "lost")
                .with("agent", "hunter-2")
                .with("via", "planned kill"),
            r#"{"t":12.5,"wall_s":2.5,"event":"lost","agent":"hunter-2","via":"planned kill"}"#,
        ),
        (
            "world/src/world.rs accept_command",
            Event::new(15.3, "rejoin").with("agent", "hunter-2".to_string()),
            r#"{"t":15.3,"wall_s":2.75,"event":"rejoin","agent":"hunter-2"}"#,
        ),
        (
            "world/src/world.rs engage_failsafe",
            Event::new(12.5, "failsafe")
                .with("agent", "hunter-2".to_string())
                .with("reason", "silent for 3 ticks"),
            r#"{"t":12.5,"wall_s":3.0,"event":"failsafe","agent":"hunter-2","reason":"silent for 3 ticks"}"#,
        ),
        (
            "world/src/world.rs substep",
            Event::new(3.002, "collision")
                .with("kind", "ground")
                .with("agent", "hunter-0".to_string())
                .with("speed_mps", 1.25),
            r#"{"t":3.002,"wall_s":3.25,"event":"collision","agent":"hunter-0","kind":"ground","speed_mps":1.25}"#,
        ),
        (
            "world/src/world.rs check_collisions",
            Event::new(4.1, "collision")
                .with("kind", "uav")
                .with("agents", hunters(&[0, 1]))
                .with("distance_m", 0.375),
            r#"{"t":4.1,"wall_s":3.5,"event":"collision","agents":["hunter-0","hunter-1"],"distance_m":0.375,"kind":"uav"}"#,
        ),
        (
            "world/src/world.rs check_collisions",
            Event::new(4.1, "collision")
                .with("kind", "obstacle")
                .with("agent", "target".to_string())
                .with("obstacle", 3usize),
            r#"{"t":4.1,"wall_s":3.75,"event":"collision","agent":"target","kind":"obstacle","obstacle":3}"#,
        ),
        (
            "world/src/world.rs failsafe descent",
            Event::new(20.0, "landed").with("agent", "hunter-2".to_string()),
            r#"{"t":20.0,"wall_s":4.0,"event":"landed","agent":"hunter-2"}"#,
        ),
        (
            "world/src/world.rs after_period",
            Event::new(21.5, "capture")
                .with("capture_time_s", 19.5)
                .with("hunters", 4usize),
            r#"{"t":21.5,"wall_s":4.25,"event":"capture","capture_time_s":19.5,"hunters":4}"#,
        ),
        (
            "world/src/world.rs after_period",
            Event::new(40.0, "recapture")
                .with("since_s", 38.0)
                .with("hunters", 3usize),
            r#"{"t":40.0,"wall_s":4.5,"event":"recapture","hunters":3,"since_s":38.0}"#,
        ),
        (
            "world/src/world.rs after_period",
            Event::new(30.0, "encirclement_lost"),
            r#"{"t":30.0,"wall_s":4.75,"event":"encirclement_lost"}"#,
        ),
        (
            "agents/src/coordinator.rs step",
            Event::new(13.0, "resume").with("epoch", 2u64),
            r#"{"t":13.0,"wall_s":5.0,"event":"resume","epoch":2}"#,
        ),
        (
            "agents/src/coordinator.rs step",
            Event::new(12.8, "detection")
                .with("agent", "hunter-2".to_string())
                .with("via", "heartbeat"),
            r#"{"t":12.8,"wall_s":5.25,"event":"detection","agent":"hunter-2","via":"heartbeat"}"#,
        ),
        (
            "agents/src/coordinator.rs step",
            Event::new(0.0, "assignment")
                .with("epoch", 1u64)
                .with("live", hunters(&[0, 1]))
                .with("shape", "pair")
                .with("radius_m", 2.0)
                .with("offsets", vec![vec![2.0, 0.0, 0.0], vec![-2.0, 0.0, -0.5]]),
            r#"{"t":0.0,"wall_s":5.5,"event":"assignment","epoch":1,"live":["hunter-0","hunter-1"],"offsets":[[2.0,0.0,0.0],[-2.0,0.0,-0.5]],"radius_m":2.0,"shape":"pair"}"#,
        ),
        (
            "agents/src/coordinator.rs step",
            Event::new(8.4, "gate").with("go", true).with("epoch", 1u64),
            r#"{"t":8.4,"wall_s":5.75,"event":"gate","epoch":1,"go":true}"#,
        ),
    ]
}

/// Every kind of line in events.jsonl, exactly as today.
#[test]
fn every_event_kind_writes_its_golden_line() {
    let cases = cases();
    let events: Vec<Event> = cases
        .iter()
        .enumerate()
        .map(|(i, (_, e, _))| at_wall(e.clone(), 0.25 * i as f64))
        .collect();
    let lines = written(&events);
    assert_eq!(lines.len(), cases.len());
    for ((producer, _, golden), line) in cases.iter().zip(&lines) {
        assert_eq!(line, golden, "{producer}");
    }
}

/// Where [`a_full_disk_leaves_events_jsonl_at_its_last_whole_line`] has its child write.
const CHILD_DIR: &str = "SWARMHUNT_EVENTS_CHILD_DIR";

/// The child of the test below (it does nothing in a normal run): writes events under a 4 KiB
/// file-size limit until a write fails.
#[test]
fn child_writes_events_until_the_disk_is_full() {
    let Some(dir) = std::env::var_os(CHILD_DIR) else {
        return;
    };
    let mut w = EventWriter::open(std::path::Path::new(&dir)).expect("events.jsonl");
    for i in 0..10_000 {
        let e = Event::new(f64::from(i) * 0.1, "detection")
            .with("agent", "hunter-3")
            .with("via", "node state, written until the disk is full");
        if w.write(&e).is_err() {
            // What comes after a cut-back starts a line of its own.
            let _ = w.write(&Event::new(0.0, "x"));
            return;
        }
    }
    panic!("the file-size limit never stopped a write");
}

/// A full disk (a file-size limit fails a write the same way: short, then an error) leaves
/// events.jsonl at its last whole line. Before, the cut-off line stayed in the file.
#[test]
fn a_full_disk_leaves_events_jsonl_at_its_last_whole_line() {
    let dir = std::env::temp_dir().join(format!("swarmhunt-events-full-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    let me = std::env::current_exe().expect("test binary");
    // bash's `ulimit -f` counts KiB; SIGXFSZ ignored, a write past the limit fails (EFBIG).
    let script = format!(
        "trap '' XFSZ; ulimit -f 4; exec '{}' --exact child_writes_events_until_the_disk_is_full",
        me.display()
    );
    let out = std::process::Command::new("bash")
        .args(["-c", &script])
        .env(CHILD_DIR, &dir)
        .output()
        .expect("bash");
    let text = std::fs::read(dir.join(EVENTS_FILE)).expect("events.jsonl");
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert!(
        text.len() > 3000 && text.len() <= 4096,
        "{} bytes",
        text.len()
    );
    assert_eq!(text.last(), Some(&b'\n'), "a cut-off line at the end");
    for line in String::from_utf8(text).expect("UTF-8").lines() {
        serde_json::from_str::<serde_json::Value>(line).unwrap_or_else(|e| panic!("{e}: {line}"));
    }
}
