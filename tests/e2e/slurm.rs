//! A real Slurm on this machine: the scripts of `swarmhunt batch --emit slurm` run a batch as a
//! job array of four tasks and the dependent merge job, and the merged batch equals the local
//! one. The test starts its own munged, slurmctld and slurmd (Debian's `munge` and `slurm-wlm`,
//! as root) with a configuration, key, ports and state of its own in a temporary folder, and
//! stops them, pass or fail. Without Slurm (or root) it is skipped, and says how to get it
//! (crate::needs).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::batch::{LIMIT, batch, json, path, without_wall};
use crate::support::{TempDir, run_swarmhunt, swarmhunt};

/// The daemons of a one-node cluster, stopped on drop.
struct Cluster {
    conf: PathBuf,
    daemons: Vec<(&'static str, Child)>,
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free port")
        .port()
}

fn hostname() -> String {
    let out = Command::new("hostname")
        .arg("-s")
        .output()
        .expect("hostname");
    String::from_utf8_lossy(&out.stdout).trim().to_string()
}

impl Cluster {
    fn start(dir: &Path) -> Self {
        for d in ["state", "spool", "munge"] {
            std::fs::create_dir_all(dir.join(d)).expect("cluster folders");
        }
        use std::os::unix::fs::PermissionsExt as _;
        let munge = dir.join("munge");
        std::fs::set_permissions(&munge, std::fs::Permissions::from_mode(0o711)).expect("chmod");
        let key = munge.join("munge.key");
        let bytes: Vec<u8> = (0..1024u32)
            .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
            .collect();
        std::fs::write(&key, bytes).expect("munge key");
        std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o400)).expect("chmod");
        let socket = munge.join("munge.sock");
        let node = hostname();
        let d = dir.display();
        let conf = dir.join("slurm.conf");
        std::fs::write(
            &conf,
            format!(
                "ClusterName=swarmhunt-test\n\
                 SlurmctldHost={node}\n\
                 SlurmUser=root\n\
                 SlurmdUser=root\n\
                 AuthType=auth/munge\n\
                 AuthInfo=socket={socket}\n\
                 CredType=cred/munge\n\
                 SlurmctldPort={}\n\
                 SlurmdPort={}\n\
                 StateSaveLocation={d}/state\n\
                 SlurmdSpoolDir={d}/spool\n\
                 SlurmctldPidFile={d}/slurmctld.pid\n\
                 SlurmdPidFile={d}/slurmd.pid\n\
                 SlurmctldLogFile={d}/slurmctld.log\n\
                 SlurmdLogFile={d}/slurmd.log\n\
                 ProctrackType=proctrack/linuxproc\n\
                 TaskPlugin=task/none\n\
                 SelectType=select/cons_tres\n\
                 SelectTypeParameters=CR_Core\n\
                 ReturnToService=2\n\
                 MpiDefault=none\n\
                 JobAcctGatherType=jobacct_gather/none\n\
                 AccountingStorageType=accounting_storage/none\n\
                 NodeName={node} CPUs=2 State=UNKNOWN\n\
                 PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n",
                free_port(),
                free_port(),
                socket = socket.display(),
            ),
        )
        .expect("slurm.conf");
        let log = |name: &str| {
            std::fs::File::create(dir.join(format!("{name}.out"))).expect("daemon log")
        };
        let spawn = |name: &'static str, cmd: &mut Command| {
            let out = log(name);
            let err = out.try_clone().expect("log");
            let child = cmd
                .env("SLURM_CONF", &conf)
                .stdin(Stdio::null())
                .stdout(out)
                .stderr(err)
                .spawn()
                .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
            (name, child)
        };
        let mut cluster = Self {
            conf: conf.clone(),
            daemons: Vec::new(),
        };
        cluster.daemons.push(spawn(
            "munged",
            Command::new("munged")
                .args(["--foreground", "--force"])
                .arg(format!("--key-file={}", key.display()))
                .arg(format!("--socket={}", socket.display()))
                .arg(format!("--pid-file={}/munged.pid", munge.display()))
                .arg(format!("--log-file={}/munged.log", munge.display()))
                .arg(format!("--seed-file={}/munged.seed", munge.display())),
        ));
        wait("munged's socket", Duration::from_secs(20), || {
            socket.exists()
        });
        cluster.daemons.push(spawn(
            "slurmctld",
            Command::new("slurmctld").args(["-D", "-i"]),
        ));
        cluster
            .daemons
            .push(spawn("slurmd", Command::new("slurmd").arg("-D")));
        wait("the node to be idle", Duration::from_secs(60), || {
            cluster.slurm("sinfo", &["-h", "-o", "%T"]).trim() == "idle"
        });
        cluster
    }

    /// A Slurm client command against this cluster; its stdout.
    fn slurm(&self, cmd: &str, args: &[&str]) -> String {
        let out = Command::new(cmd)
            .args(args)
            .env("SLURM_CONF", &self.conf)
            .stdin(Stdio::null())
            .output()
            .unwrap_or_else(|e| panic!("{cmd}: {e}"));
        String::from_utf8_lossy(&out.stdout).into_owned()
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        // No job outlives the test: cancel what is left, then stop the daemons.
        let _ = self.slurm("scancel", &["--user", "root"]);
        let start = Instant::now();
        while !self.slurm("squeue", &["-h"]).trim().is_empty()
            && start.elapsed() < Duration::from_secs(10)
        {
            std::thread::sleep(Duration::from_millis(100));
        }
        for (_, child) in self.daemons.iter_mut().rev() {
            let pid = nix::unistd::Pid::from_raw(child.id() as i32);
            let _ = nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGTERM);
            let start = Instant::now();
            while child.try_wait().ok().flatten().is_none() {
                if start.elapsed() > Duration::from_secs(10) {
                    let _ = child.kill();
                    let _ = child.wait();
                    break;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
        }
    }
}

/// Polls `ready` every 100 ms; fails the test after `limit`.
fn wait(what: &str, limit: Duration, mut ready: impl FnMut() -> bool) {
    let start = Instant::now();
    while !ready() {
        assert!(
            start.elapsed() < limit,
            "watchdog: waited {limit:?} for {what}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Are the Slurm daemons and clients here, and may this test start them? (crate::needs: a
/// skip is said, or a failure with `SWARMHUNT_REQUIRE_ALL=1`.)
fn slurm_here() -> bool {
    crate::needs::have(crate::needs::Tool::Slurm)
}

#[test]
fn an_emitted_job_array_and_its_merge_equal_the_local_batch() {
    if !slurm_here() {
        return;
    }
    let tmp = TempDir::new("slurm");
    let cluster = Cluster::start(&tmp.join("cluster"));
    let batch_args = ["scenario1", "--seeds", "24", "--duration", "20"];
    let jobs = tmp.join("jobs");
    let mut emit = vec!["batch"];
    emit.extend(batch_args);
    emit.extend(["--emit", "slurm", "--shards", "4", "--out", path(&jobs)]);
    let out = run_swarmhunt(&emit, LIMIT);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let submitted = Command::new("bash")
        .arg(jobs.join("submit.sh"))
        .env("SLURM_CONF", &cluster.conf)
        .env("SWARMHUNT", swarmhunt())
        .output()
        .expect("submit.sh");
    assert!(
        submitted.status.success(),
        "submit.sh: {}",
        String::from_utf8_lossy(&submitted.stderr)
    );
    let said = String::from_utf8_lossy(&submitted.stdout);
    assert!(said.contains("(4 tasks)"), "{said}");
    let merged = jobs.join("batch");
    wait(
        "the job array and the merge",
        Duration::from_secs(600),
        || cluster.slurm("squeue", &["-h"]).trim().is_empty(),
    );
    let logs = || {
        std::fs::read_dir(jobs.join("logs"))
            .map(|d| {
                d.flatten()
                    .map(|e| {
                        let text = std::fs::read_to_string(e.path()).unwrap_or_default();
                        format!("{}:\n{text}", e.path().display())
                    })
                    .collect::<Vec<_>>()
                    .join("\n")
            })
            .unwrap_or_default()
    };
    assert!(
        merged.join("batch.json").exists(),
        "no merged batch; logs:\n{}",
        logs()
    );
    for i in 1..=4 {
        let key = json(
            &std::fs::read_to_string(jobs.join(format!("shard-{i}/batch.json")))
                .expect("a shard's batch.json"),
        );
        assert_eq!(key["args"]["shard"]["index"], i, "{key:#}");
        assert_eq!(key["complete"], true, "{key:#}");
    }
    let local = tmp.join("local");
    batch(&batch_args, &local);
    assert_eq!(
        without_wall(&merged),
        without_wall(&local),
        "logs:\n{}",
        logs()
    );
    drop(cluster);
}
