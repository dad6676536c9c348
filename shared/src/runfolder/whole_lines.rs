//! A file written in whole lines. `BufWriter` writes whatever fits: a write cut short by a
//! full disk or a file-size limit leaves half a line at the end, and its drop writes more after
//! the error. Here lines gather in memory and go out together; a write cut short is undone back
//! to the last whole line, and the error returned.

use std::fs::File;
use std::io::{self, Seek, SeekFrom, Write};

/// Lines beyond this many bytes are written out at once, whatever the caller's rhythm.
const MAX_PENDING: usize = 1 << 16;

#[derive(Debug)]
pub struct WholeLines {
    file: File,
    pending: Vec<u8>,
    /// The file's length up to its last whole line.
    committed: u64,
}

impl WholeLines {
    /// Writes into `file` (new and empty, not in append mode: it is cut back on failure).
    pub fn new(file: File) -> Self {
        Self {
            file,
            pending: Vec::with_capacity(MAX_PENDING),
            committed: 0,
        }
    }

    /// Adds one or more whole lines (each ending in `\n`).
    pub fn push(&mut self, lines: &[u8]) -> io::Result<()> {
        self.pending.extend_from_slice(lines);
        if self.pending.len() >= MAX_PENDING {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes out what is pending; on failure the file ends at its last whole line again and
    /// the pending lines are dropped.
    pub fn flush(&mut self) -> io::Result<()> {
        if self.pending.is_empty() {
            return Ok(());
        }
        let written = self.file.write_all(&self.pending);
        let n = self.pending.len() as u64;
        self.pending.clear();
        match written {
            Ok(()) => {
                self.committed += n;
                Ok(())
            }
            Err(e) => {
                let _ = self.file.set_len(self.committed);
                let _ = self.file.seek(SeekFrom::Start(self.committed));
                Err(e)
            }
        }
    }
}

impl Drop for WholeLines {
    fn drop(&mut self) {
        let _ = self.flush();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_reach_the_file_on_flush_and_on_drop() {
        let dir = std::env::temp_dir().join(format!("whole-lines-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("f.csv");
        let mut w = WholeLines::new(File::create(&path).expect("create"));
        w.push(b"a,1\n").expect("push");
        assert_eq!(std::fs::read(&path).expect("read"), b"");
        w.flush().expect("flush");
        w.push(b"b,2\n").expect("push");
        drop(w);
        assert_eq!(std::fs::read(&path).expect("read"), b"a,1\nb,2\n");
        std::fs::remove_dir_all(&dir).expect("clean");
    }
}
