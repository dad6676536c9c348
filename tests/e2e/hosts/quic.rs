//! Encrypted links between hosts, with mutual authentication: QUIC (TLS 1.3), one
//! `--zenoh-config` file on each end giving Zenoh the certificates. The test makes a fresh
//! certificate authority for each run (rcgen), a server certificate for the host's address and a
//! client certificate for the launcher, and a second authority whose client certificate the host
//! must refuse.

use std::path::{Path, PathBuf};

use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    KeyUsagePurpose,
};
use serde_json::Value;

use super::{NetHost, fly, netns_available};
use crate::support::{RunGuard, TempDir, assert_nothing_left, summary};

/// A certificate authority that signs leaf certificates into files under `dir`.
struct Authority {
    dir: PathBuf,
    name: String,
    ca_pem: PathBuf,
    issuer: Issuer<'static, KeyPair>,
}

impl Authority {
    fn new(dir: &Path, name: &str) -> Self {
        let key = KeyPair::generate().expect("CA key");
        let mut params = CertificateParams::new(Vec::<String>::new()).expect("CA params");
        params.distinguished_name.push(DnType::CommonName, name);
        params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
        params.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
        let cert = params.self_signed(&key).expect("CA certificate");
        let ca_pem = dir.join(format!("{name}-ca.pem"));
        std::fs::write(&ca_pem, cert.pem()).expect("write CA");
        Self {
            dir: dir.to_path_buf(),
            name: name.to_string(),
            ca_pem,
            issuer: Issuer::new(params, key),
        }
    }

    /// A leaf certificate for `names` (IP addresses or DNS names) with `usage`; returns the
    /// certificate's and the key's files.
    fn leaf(
        &self,
        who: &str,
        names: &[&str],
        usage: ExtendedKeyUsagePurpose,
    ) -> (PathBuf, PathBuf) {
        let key = KeyPair::generate().expect("leaf key");
        let sans: Vec<String> = names.iter().map(|n| n.to_string()).collect();
        let mut params = CertificateParams::new(sans).expect("leaf params");
        params
            .distinguished_name
            .push(DnType::CommonName, format!("{}-{who}", self.name));
        params.extended_key_usages = vec![usage];
        let cert = params.signed_by(&key, &self.issuer).expect("sign");
        let (cert_pem, key_pem) = (
            self.dir.join(format!("{}-{who}.pem", self.name)),
            self.dir.join(format!("{}-{who}.key", self.name)),
        );
        std::fs::write(&cert_pem, cert.pem()).expect("write certificate");
        std::fs::write(&key_pem, key.serialize_pem()).expect("write key");
        (cert_pem, key_pem)
    }
}

/// A Zenoh JSON5 configuration with these `transport/link/tls` settings.
fn tls_config(path: &Path, tls: Value) -> PathBuf {
    let c = serde_json::json!({ "transport": { "link": { "tls": tls } } });
    std::fs::write(path, c.to_string()).expect("write zenoh config");
    path.to_path_buf()
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

#[test]
fn a_quic_host_serves_a_launcher_its_authority_signed_and_refuses_another() {
    if !netns_available() {
        return;
    }
    let tmp = TempDir::new("hosts-quic");
    let net = NetHost::new();
    let ours = Authority::new(tmp.path(), "ours");
    let theirs = Authority::new(tmp.path(), "theirs");
    let (server_cert, server_key) =
        ours.leaf("host", &[&net.addr], ExtendedKeyUsagePurpose::ServerAuth);
    let (client_cert, client_key) = ours.leaf("launcher", &[], ExtendedKeyUsagePurpose::ClientAuth);
    let (rogue_cert, rogue_key) = theirs.leaf("launcher", &[], ExtendedKeyUsagePurpose::ClientAuth);
    let host_cfg = tls_config(
        &tmp.join("host.json5"),
        serde_json::json!({
            "root_ca_certificate": s(&ours.ca_pem),
            "listen_certificate": s(&server_cert),
            "listen_private_key": s(&server_key),
            "enable_mtls": true,
        }),
    );
    let launcher_cfg = |name: &str, cert: &Path, key: &Path| {
        tls_config(
            &tmp.join(name),
            serde_json::json!({
                "root_ca_certificate": s(&ours.ca_pem),
                "connect_certificate": s(cert),
                "connect_private_key": s(key),
                "enable_mtls": true,
            }),
        )
    };
    let good = launcher_cfg("launcher.json5", &client_cert, &client_key);
    // Trusts the host, but its own certificate is from another authority.
    let rogue = launcher_cfg("rogue.json5", &rogue_cert, &rogue_key);
    let endpoint = format!("quic/{}:7447", net.addr);
    let mut host = net.serve_with(
        &tmp.join("host.log"),
        &endpoint,
        &["--zenoh-config", s(&host_cfg)],
    );
    let hosts = format!("b={endpoint}");
    let run = |dir: &Path, cfg: &Path| {
        fly(
            &[
                "run",
                "scenario2",
                "--mode",
                "lockstep",
                "--hosts",
                &hosts,
                "--place",
                "hunter-3@b",
                "--zenoh-config",
                s(cfg),
            ],
            dir,
        )
    };

    let refused_dir = tmp.join("refused");
    let _g1 = RunGuard::new(&refused_dir);
    let refused = run(&refused_dir, &rogue);
    let err = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(1), "{err}");
    assert!(
        err.contains("host `b`") && err.contains("cannot be reached"),
        "{err}"
    );
    // Refused at the start: no agent was started.
    assert!(!refused_dir.join("pids.json").exists());

    // The same host (it serves one run, and the refused launcher never made one) serves ours.
    let dir = tmp.join("run");
    let _g2 = RunGuard::new(&dir);
    let out = run(&dir, &good);
    super::ok(&out);
    assert_eq!(summary(&dir)["captured"], true);
    // Encryption changes nothing of the hunt: byte-identical to in process.
    let inproc = tmp.join("inproc");
    super::assert_scenario2_as_in_process(&dir, &inproc, &["trajectory.csv", "vertices.csv"]);
    super::assert_host_bridge_moved_the_run(&dir);
    assert!(
        host.ended_within(std::time::Duration::from_secs(10)),
        "the host did not end:\n{}",
        host.log_text()
    );
    assert_nothing_left(&dir);
    super::assert_host_clean(&net, &dir, 0);
}

/// A quic/ endpoint without certificates is bad input on both ends, said before anything starts,
/// and so is tls/ (its links drop under load in this Zenoh: quic/ is the encrypted link).
#[test]
fn a_quic_endpoint_without_a_zenoh_config_and_a_tls_one_are_refused_up_front() {
    let tmp = TempDir::new("hosts-quic-bad");
    let dir = tmp.join("run");
    let out = fly(
        &["run", "scenario2", "--hosts", "b=quic/10.255.0.1:7447"],
        &dir,
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--zenoh-config"), "{err}");
    let tls = fly(
        &["run", "scenario2", "--hosts", "b=tls/10.255.0.1:7447"],
        &dir,
    );
    let err = String::from_utf8_lossy(&tls.stderr);
    assert_eq!(tls.status.code(), Some(2), "{err}");
    assert!(err.contains("use quic/"), "{err}");
    let host = crate::support::run_swarmhunt(
        &["host", "--once", "--listen", "quic/127.0.0.1:7447"],
        std::time::Duration::from_secs(30),
    );
    let err = String::from_utf8_lossy(&host.stderr);
    assert_eq!(host.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--listen") && err.contains("--zenoh-config"),
        "{err}"
    );
    let missing = crate::support::run_swarmhunt(
        &[
            "host",
            "--listen",
            "quic/127.0.0.1:7447",
            "--zenoh-config",
            s(&tmp.join("nowhere.json5")),
        ],
        std::time::Duration::from_secs(30),
    );
    let err = String::from_utf8_lossy(&missing.stderr);
    assert_eq!(missing.status.code(), Some(2), "{err}");
    assert!(err.contains("nowhere.json5"), "{err}");
}
