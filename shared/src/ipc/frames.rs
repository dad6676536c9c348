//! The frames a run's messages travel in off shared memory (between hosts, and over Zenoh on
//! one host): each message its bytes behind a channel tag, an index and a length, so that a
//! reader checks every frame before it trusts one.

use super::Channel;

/// The frame header: channel tag, channel index, payload length.
const HEADER: usize = 1 + 2 + 4;

/// Appends one message to a batch.
pub fn push_frame(batch: &mut Vec<u8>, ch: Channel, bytes: &[u8]) {
    let (tag, index) = ch.code();
    batch.push(tag);
    batch.extend_from_slice(&index.to_le_bytes());
    batch.extend_from_slice(&(bytes.len() as u32).to_le_bytes());
    batch.extend_from_slice(bytes);
}

/// A batch cut at frame boundaries into parts of at most `max` bytes (a frame longer than `max`
/// goes alone): the parts, read in order, are the batch's frames in order.
pub fn split_batch(batch: &[u8], max: usize) -> Vec<&[u8]> {
    let mut parts = Vec::new();
    let (mut start, mut at) = (0, 0);
    while at < batch.len() {
        let len = batch.get(at + 3..at + HEADER).map_or(batch.len(), |l| {
            HEADER + u32::from_le_bytes([l[0], l[1], l[2], l[3]]) as usize
        });
        let end = (at + len).min(batch.len());
        if end - start > max && at > start {
            parts.push(&batch[start..at]);
            start = at;
        }
        at = end;
    }
    if start < batch.len() {
        parts.push(&batch[start..]);
    }
    parts
}

/// A batch that cannot be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    #[error("a frame is cut off at byte {0}")]
    CutOff(usize),
    #[error("unknown channel tag {0}")]
    UnknownChannel(u8),
    #[error("{0:?}: {1} bytes, a message has {2}")]
    Length(Channel, usize, usize),
}

/// The messages of a batch, in order; the whole batch is refused if any frame is malformed.
pub fn read_frames(batch: &[u8]) -> Result<Vec<(Channel, &[u8])>, FrameError> {
    let mut out = Vec::new();
    let mut at = 0;
    while at < batch.len() {
        let head = batch.get(at..at + HEADER).ok_or(FrameError::CutOff(at))?;
        let tag = head[0];
        let index = u16::from_le_bytes([head[1], head[2]]);
        let len = u32::from_le_bytes([head[3], head[4], head[5], head[6]]) as usize;
        let ch = Channel::from_code(tag, index).ok_or(FrameError::UnknownChannel(tag))?;
        if len != ch.message_len() {
            return Err(FrameError::Length(ch, len, ch.message_len()));
        }
        let body = batch
            .get(at + HEADER..at + HEADER + len)
            .ok_or(FrameError::CutOff(at))?;
        out.push((ch, body));
        at += HEADER + len;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn msg(ch: Channel, fill: u8) -> Vec<u8> {
        vec![fill; ch.message_len()]
    }

    #[test]
    fn frames_come_back_in_order() {
        let sent = [
            (Channel::State(2), msg(Channel::State(2), 7)),
            (Channel::Cmd(2), msg(Channel::Cmd(2), 9)),
            (Channel::Hello, msg(Channel::Hello, 1)),
        ];
        let mut batch = Vec::new();
        for (ch, m) in &sent {
            push_frame(&mut batch, *ch, m);
        }
        let got = read_frames(&batch).unwrap();
        assert_eq!(got.len(), 3);
        for ((ch, m), (gch, gm)) in sent.iter().zip(&got) {
            assert_eq!(ch, gch);
            assert_eq!(&m[..], *gm);
        }
    }

    #[test]
    fn a_malformed_batch_is_refused() {
        let mut batch = Vec::new();
        push_frame(&mut batch, Channel::Tick, &msg(Channel::Tick, 3));
        let cut = &batch[..batch.len() - 1];
        assert_eq!(read_frames(cut), Err(FrameError::CutOff(0)));
        let mut wrong = Vec::new();
        push_frame(&mut wrong, Channel::Tick, &[0; 5]);
        assert_eq!(
            read_frames(&wrong),
            Err(FrameError::Length(
                Channel::Tick,
                5,
                Channel::Tick.message_len()
            ))
        );
        let mut unknown = batch.clone();
        unknown[0] = 99;
        assert_eq!(read_frames(&unknown), Err(FrameError::UnknownChannel(99)));
    }

    #[test]
    fn a_batch_split_in_parts_is_the_same_frames_in_order() {
        let mut batch = Vec::new();
        let mut sent = Vec::new();
        for i in 0..40u16 {
            let ch = if i % 3 == 0 {
                Channel::Obs(i)
            } else {
                Channel::State(i)
            };
            push_frame(&mut batch, ch, &msg(ch, i as u8));
            sent.push(ch);
        }
        let obs = Channel::Obs(0).message_len() + HEADER;
        for max in [
            1,
            obs,
            obs + 1,
            3 * obs,
            batch.len() / 2,
            batch.len(),
            usize::MAX,
        ] {
            let parts = split_batch(&batch, max);
            assert_eq!(parts.concat(), batch, "max {max}");
            let mut got = Vec::new();
            for p in &parts {
                let frames = read_frames(p).expect("each part is a batch");
                assert!(
                    p.len() <= max || frames.len() == 1,
                    "max {max}: {}",
                    p.len()
                );
                got.extend(frames.into_iter().map(|(ch, _)| ch));
            }
            assert_eq!(got, sent, "max {max}");
        }
        assert!(split_batch(&[], 10).is_empty());
    }
}
