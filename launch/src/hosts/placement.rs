//! Where each agent of a run across hosts runs, and what follows from it for the bridges: which
//! end writes each channel, which ends read it, and so what each end's bridge reads off its
//! shared memory, writes into it, and sends last.
//!
//! An end is the launcher (`None`) or `hosts[h]` (`Some(h)`). The launcher is the hub: a host
//! talks only to it, and it passes on what one host sends that another reads.

use std::collections::BTreeSet;

use serde::{Deserialize, Serialize};
use swarmhunt_shared::AgentId;
use swarmhunt_shared::ipc::Channel;

use super::HostSpec;

/// One end of a run: `None` the launcher, `Some(h)` host `h` of `--hosts`.
pub type End = Option<usize>;

/// Where the world, the coordinator and each hunter run.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Placement {
    pub world: End,
    pub coordinator: End,
    pub hunters: Vec<End>,
}

impl Placement {
    /// Everything with the launcher.
    pub fn local(hunters: usize) -> Self {
        Self {
            world: None,
            coordinator: None,
            hunters: vec![None; hunters],
        }
    }

    /// Where `agent` runs (a hunter beyond the team: with the launcher).
    pub fn of(&self, agent: AgentId) -> End {
        match agent {
            AgentId::World => self.world,
            AgentId::Coordinator => self.coordinator,
            AgentId::Hunter(i) => self.hunters.get(i).copied().flatten(),
        }
    }

    /// Every agent of the run: the world, the coordinator, the hunters in order.
    pub fn agents(&self) -> impl Iterator<Item = AgentId> + '_ {
        [AgentId::World, AgentId::Coordinator]
            .into_iter()
            .chain((0..self.hunters.len()).map(AgentId::Hunter))
    }

    /// The agents that run at `end`.
    pub fn on(&self, end: End) -> Vec<AgentId> {
        self.agents().filter(|&a| self.of(a) == end).collect()
    }

    /// Every channel of the run, in the order a bridge opens them.
    fn channels(&self) -> Vec<Channel> {
        let n = self.hunters.len() as u16;
        let mut all = vec![
            Channel::Tick,
            Channel::Target,
            Channel::Assign,
            Channel::Hello,
        ];
        all.extend((0..n).map(Channel::State));
        all.extend((0..n).map(Channel::Obs));
        all.extend((0..n).map(Channel::Cmd));
        all
    }

    /// The ends whose processes write `ch`.
    pub fn writers(&self, ch: Channel) -> BTreeSet<End> {
        let hunter = |i: u16| self.of(AgentId::Hunter(i.into()));
        match ch {
            Channel::Tick | Channel::Target | Channel::Obs(_) => [self.world].into(),
            Channel::State(i) | Channel::Cmd(i) => [hunter(i)].into(),
            Channel::Assign => [self.coordinator].into(),
            // Every agent but the world says hello.
            Channel::Hello => self
                .agents()
                .filter(|&a| a != AgentId::World)
                .map(|a| self.of(a))
                .collect(),
        }
    }

    /// The ends whose processes read `ch`. The launcher always reads the tick: its supervisor
    /// watches the run by it.
    pub fn readers(&self, ch: Channel) -> BTreeSet<End> {
        let all_hunters = || self.hunters.iter().copied();
        match ch {
            Channel::Tick => all_hunters().chain([self.coordinator, None]).collect(),
            Channel::Target => [self.coordinator].into(),
            Channel::Obs(i) => [self.of(AgentId::Hunter(i.into()))].into(),
            Channel::State(i) => self
                .hunters
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != usize::from(i))
                .map(|(_, &e)| e)
                .chain([self.coordinator])
                .collect(),
            Channel::Cmd(_) | Channel::Hello => [self.world].into(),
            Channel::Assign => all_hunters().chain([self.world]).collect(),
        }
    }

    /// What `end`'s bridge reads off its shared memory: written there, read elsewhere.
    pub fn reads_at(&self, end: End) -> Vec<Channel> {
        self.channels()
            .into_iter()
            .filter(|&ch| {
                self.writers(ch).contains(&end) && self.readers(ch).iter().any(|&r| r != end)
            })
            .collect()
    }

    /// What `end`'s bridge writes into its shared memory: what it [`wants`](Self::wants). It
    /// never reads one of them too, which would echo: a channel read out is read elsewhere, one
    /// written in is read here; only hellos have writers on several ends, and they are read at
    /// the world's end alone.
    pub fn writes_at(&self, end: End) -> Vec<Channel> {
        self.channels()
            .into_iter()
            .filter(|&ch| self.wants(end, ch))
            .collect()
    }

    /// Does `end` want `ch` from the others: read there, written by some other end?
    pub fn wants(&self, end: End, ch: Channel) -> bool {
        self.readers(ch).contains(&end) && self.writers(ch).iter().any(|&w| w != end)
    }

    /// The channels `end` sends after everything read with them, because they let the others
    /// go on: from the world's end the tick (the world publishes it once every command and the
    /// assignment are in); from any other, the commands and the assignment (the world goes on
    /// once it has them). What a process published before them arrives before them.
    pub fn sends_last(&self, end: End) -> fn(Channel) -> bool {
        if end == self.world {
            |c| c == Channel::Tick
        } else {
            |c| matches!(c, Channel::Cmd(_) | Channel::Assign)
        }
    }
}

/// The placement of a team of `hunters` on the launcher and `hosts`, from `--place` entries:
/// `world@NAME`, `coordinator@NAME`, `hunter-I@NAME`, `hunter-I..J@NAME` (inclusive). The
/// world and the coordinator stay with the launcher unless placed. When no entry names a
/// hunter, the hunters are spread evenly over the launcher and the hosts in contiguous blocks,
/// the launcher's first; when one does, the hunters not named stay with the launcher.
pub fn place(hunters: usize, hosts: &[HostSpec], places: &[String]) -> Result<Placement, String> {
    let mut out = Placement::local(hunters);
    let names_a_hunter = places.iter().any(|p| p.starts_with("hunter-"));
    if !names_a_hunter {
        let ends = hosts.len() + 1;
        for (i, slot) in out.hunters.iter_mut().enumerate() {
            *slot = (i * ends / hunters.max(1)).checked_sub(1);
        }
    }
    for p in places {
        let bad = || {
            format!(
                "--place: `{p}` is not world@HOST, coordinator@HOST, hunter-I@HOST or \
                 hunter-I..J@HOST"
            )
        };
        let (who, host) = p.split_once('@').ok_or_else(bad)?;
        let h = hosts
            .iter()
            .position(|s| s.name.as_str() == host)
            .ok_or_else(|| format!("--place: `{p}`: no host `{host}` in --hosts"))?;
        match who {
            "world" => out.world = Some(h),
            "coordinator" => out.coordinator = Some(h),
            _ => {
                let range = who.strip_prefix("hunter-").ok_or_else(bad)?;
                let (a, b) = range.split_once("..").unwrap_or((range, range));
                let a: usize = a.parse().map_err(|_| bad())?;
                let b: usize = b.parse().map_err(|_| bad())?;
                if a > b || b >= hunters {
                    return Err(format!(
                        "--place: `{p}`: the scenario has hunters 0..{}",
                        hunters.saturating_sub(1)
                    ));
                }
                for slot in &mut out.hunters[a..=b] {
                    *slot = Some(h);
                }
            }
        }
    }
    Ok(out)
}

/// Checks a placement against the hosts: each runs some agent (so a bad `--place` fails
/// before anything starts).
pub fn check_placement(placement: &Placement, hosts: &[HostSpec]) -> Result<(), String> {
    for (h, host) in hosts.iter().enumerate() {
        if placement.on(Some(h)).is_empty() {
            return Err(format!(
                "--hosts: host `{}` has no agent placed on it",
                host.name
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hosts(names: &[&str]) -> Vec<HostSpec> {
        names
            .iter()
            .enumerate()
            .map(|(i, n)| HostSpec {
                name: n.parse().expect("a host name"),
                endpoint: format!("tcp/10.0.0.{i}:7447"),
            })
            .collect()
    }

    fn hunters_on(p: &Placement, h: usize) -> Vec<usize> {
        p.on(Some(h)).iter().filter_map(|a| a.hunter()).collect()
    }

    #[test]
    fn a_host_without_agents_is_refused() {
        let h = hosts(&["b", "c"]);
        let p = place(4, &h, &["hunter-0..1@b".into()]).unwrap();
        let e = check_placement(&p, &h).expect_err("c has none");
        assert!(e.contains("`c`"), "{e}");
        let p = place(4, &h, &["hunter-0@b".into(), "hunter-1@c".into()]).unwrap();
        assert!(check_placement(&p, &h).is_ok());
        let p = place(4, &h, &["hunter-0..3@b".into(), "world@c".into()]).unwrap();
        assert!(check_placement(&p, &h).is_ok(), "the world is c's agent");
    }

    #[test]
    fn hunters_spread_evenly_with_the_launchers_first() {
        let p = place(12, &hosts(&["b", "c"]), &[]).unwrap();
        assert_eq!(hunters_on(&p, 0), (4..8).collect::<Vec<_>>());
        assert_eq!(hunters_on(&p, 1), (8..12).collect::<Vec<_>>());
        assert!(p.hunters[..4].iter().all(Option::is_none));
        assert_eq!((p.world, p.coordinator), (None, None));
        let p = place(4, &hosts(&["b"]), &[]).unwrap();
        assert_eq!(p.hunters, vec![None, None, Some(0), Some(0)]);
        // Placing the world alone leaves the hunters spread.
        let p = place(4, &hosts(&["b"]), &["world@b".into()]).unwrap();
        assert_eq!(p.hunters, vec![None, None, Some(0), Some(0)]);
        assert_eq!(p.world, Some(0));
    }

    #[test]
    fn place_puts_agents_and_ranges_on_named_hosts() {
        let h = hosts(&["b", "c"]);
        let places = [
            "hunter-0..1@c".into(),
            "hunter-4@b".into(),
            "coordinator@c".into(),
            "world@b".into(),
        ];
        let p = place(6, &h, &places).unwrap();
        assert_eq!(p.hunters, vec![Some(1), Some(1), None, None, Some(0), None]);
        assert_eq!((p.world, p.coordinator), (Some(0), Some(1)));
        assert_eq!(
            p.on(Some(0)),
            vec![AgentId::World, AgentId::Hunter(4)],
            "an end's agents, the world first"
        );
        for bad in [
            "hunter-0@x",
            "hunter-9@b",
            "h-0@b",
            "hunter-3..1@b",
            "hunter-0",
            "worlds@b",
            "world@x",
        ] {
            assert!(place(6, &h, &[bad.into()]).is_err(), "{bad}");
        }
    }

    #[test]
    fn every_channel_read_elsewhere_leaves_its_writers_end_and_reaches_its_readers() {
        // The world on b, the coordinator on c, hunters 0 here, 1 on b, 2 on c.
        let p = Placement {
            world: Some(0),
            coordinator: Some(1),
            hunters: vec![None, Some(0), Some(1)],
        };
        let ends = [None, Some(0), Some(1)];
        for ch in p.channels() {
            for &to in &ends {
                let read_there = p.readers(ch).contains(&to);
                let written_elsewhere = p.writers(ch).iter().any(|&w| w != to);
                // Delivered exactly when read there and written elsewhere, from an end that
                // reads it out.
                let wanted = p.wants(to, ch);
                assert_eq!(wanted, read_there && written_elsewhere, "{ch:?} to {to:?}");
                if wanted {
                    let sent = ends
                        .iter()
                        .filter(|&&from| from != to)
                        .any(|&from| p.reads_at(from).contains(&ch));
                    assert!(sent, "{ch:?} for {to:?}: no end reads it out");
                }
            }
            for &end in &ends {
                let (r, w) = (p.reads_at(end), p.writes_at(end));
                assert!(
                    !(r.contains(&ch) && w.contains(&ch)),
                    "{ch:?} echoes at {end:?}"
                );
            }
        }
        // The tick comes to the launcher (its supervisor) with no agent of the run there.
        let p2 = Placement {
            world: Some(0),
            coordinator: Some(0),
            hunters: vec![Some(0)],
        };
        assert!(p2.writes_at(None).contains(&Channel::Tick));
        assert_eq!(p2.writes_at(None), vec![Channel::Tick]);
        // Hellos go to the world's end only.
        assert!(p.writes_at(Some(0)).contains(&Channel::Hello));
        assert!(!p.writes_at(None).contains(&Channel::Hello));
        assert!(p.reads_at(None).contains(&Channel::Hello));
        // The tick goes last from the world's end; commands and the assignment from the others.
        assert!(p.sends_last(Some(0))(Channel::Tick));
        assert!(!p.sends_last(Some(0))(Channel::Cmd(1)));
        assert!(p.sends_last(Some(1))(Channel::Assign));
        assert!(p.sends_last(None)(Channel::Cmd(0)));
        assert!(!p.sends_last(None)(Channel::State(0)));
    }

    #[test]
    fn with_the_world_here_the_launcher_reads_what_it_did_before() {
        // Hunters 0..1 here, 2..3 on b: the hub reads the tick, the target is not needed.
        let p = place(4, &hosts(&["b"]), &["hunter-2..3@b".into()]).unwrap();
        let reads = p.reads_at(None);
        assert!(reads.contains(&Channel::Tick) && reads.contains(&Channel::Assign));
        assert!(
            !reads.contains(&Channel::Target),
            "no one elsewhere reads it"
        );
        assert!(reads.contains(&Channel::Obs(2)) && !reads.contains(&Channel::Obs(1)));
        assert_eq!(
            p.writes_at(None),
            vec![
                Channel::Hello,
                Channel::State(2),
                Channel::State(3),
                Channel::Cmd(2),
                Channel::Cmd(3)
            ]
        );
        assert_eq!(
            p.writes_at(Some(0)),
            vec![
                Channel::Tick,
                Channel::Assign,
                Channel::State(0),
                Channel::State(1),
                Channel::Obs(2),
                Channel::Obs(3)
            ]
        );
    }
}
