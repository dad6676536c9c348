//! What a host sends back to the launcher besides its agents' starts and exits: the lines its
//! world or coordinator add to events.jsonl as they come, and at the end every file its agents
//! wrote.

use std::path::{Path, PathBuf};

use crate::hosts::wire::Report;

/// The lines the agents here append to events.jsonl, read as they come.
pub(super) struct EventTail {
    path: PathBuf,
    /// Bytes of the file already sent (whole lines only).
    sent: u64,
}

impl EventTail {
    pub(super) fn new(path: PathBuf) -> Self {
        Self { path, sent: 0 }
    }

    /// The whole lines added since the last call; a line still being written waits.
    fn new_lines(&mut self) -> Option<String> {
        use std::io::{Read, Seek, SeekFrom};
        let mut f = std::fs::File::open(&self.path).ok()?;
        f.seek(SeekFrom::Start(self.sent)).ok()?;
        let mut bytes = Vec::new();
        f.read_to_end(&mut bytes).ok()?;
        let whole = bytes.iter().rposition(|&b| b == b'\n')? + 1;
        bytes.truncate(whole);
        self.sent += whole as u64;
        Some(String::from_utf8_lossy(&bytes).into_owned())
    }

    pub(super) fn send_new(&mut self, report: &impl Fn(&Report)) {
        if let Some(lines) = self.new_lines() {
            report(&Report::Events { lines });
        }
    }
}

/// Every file under `dir`, as paths relative to it.
pub(super) fn gather(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        let mut entries: Vec<_> = entries.flatten().map(|e| e.path()).collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                stack.push(p);
            } else if let (Ok(rel), Ok(bytes)) = (p.strip_prefix(dir), std::fs::read(&p)) {
                out.push((rel.to_string_lossy().into_owned(), bytes));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_event_tail_sends_whole_lines_once_each() {
        use std::io::Write;
        let path =
            std::env::temp_dir().join(format!("swarmhunt-tail-{}.jsonl", std::process::id()));
        let _ = std::fs::remove_file(&path);
        let mut tail = EventTail::new(path.clone());
        assert_eq!(tail.new_lines(), None, "no file yet");
        let mut f = std::fs::File::create(&path).unwrap();
        f.write_all(b"{\"a\":1}\n{\"b\":").unwrap();
        assert_eq!(tail.new_lines().as_deref(), Some("{\"a\":1}\n"));
        assert_eq!(tail.new_lines(), None, "half a line waits");
        f.write_all(b"2}\n{\"c\":3}\n").unwrap();
        assert_eq!(tail.new_lines().as_deref(), Some("{\"b\":2}\n{\"c\":3}\n"));
        assert_eq!(tail.new_lines(), None, "nothing new");
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn gather_finds_every_file_with_its_relative_path() {
        let dir = std::env::temp_dir().join(format!("swarmhunt-gather-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("agents")).unwrap();
        std::fs::write(dir.join("agents/hunter-2.json"), b"{}").unwrap();
        std::fs::write(dir.join("top.txt"), b"x").unwrap();
        let mut got: Vec<(String, Vec<u8>)> = gather(&dir);
        got.sort();
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(
            got,
            vec![
                ("agents/hunter-2.json".to_string(), b"{}".to_vec()),
                ("top.txt".to_string(), b"x".to_vec())
            ]
        );
    }
}
