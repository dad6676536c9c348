//! Names that end up in file paths, Zenoh key expressions and process arguments: a run's id and
//! a host's name. Whatever arrives from another process or machine is parsed into one of these
//! before it is used, and the form is strict — 1 to [`MAX_NAME_LEN`] of `A–Z a–z 0–9 _ -` — so a
//! name can neither climb out of its folder (`/`, `..`) nor widen a key expression (`*`, `$`).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The longest name: run ids name sockets, whose paths the kernel caps at 107 bytes.
pub const MAX_NAME_LEN: usize = 32;

/// A name that does not have the strict form.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{kind} `{shown}` {why}")]
pub struct NameError {
    pub kind: &'static str,
    /// The name as given, escaped and cut short (it may be long, or hold control characters).
    pub shown: String,
    pub why: &'static str,
}

/// Checks that `name` has the strict form; `kind` names it in the error (`run id`, `host name`).
pub fn check_name(kind: &'static str, name: &str) -> Result<(), NameError> {
    let why = if name.is_empty() {
        Some("is empty")
    } else if name.len() > MAX_NAME_LEN {
        Some("is longer than 32 characters")
    } else if !name
        .bytes()
        .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
    {
        Some("may hold only letters, digits, `_` and `-`")
    } else {
        None
    };
    match why {
        None => Ok(()),
        Some(why) => Err(NameError {
            kind,
            shown: name.chars().take(40).flat_map(char::escape_debug).collect(),
            why,
        }),
    }
}

/// A run's id: it names the run's shared-memory files, its root and lock in the runtime folder,
/// and its Zenoh keys between hosts.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RunId(String);

impl RunId {
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// This id with `suffix` appended (a host's own id for its part of a run: `<id>h<slot>`).
    pub fn with_suffix(&self, suffix: &str) -> Result<RunId, NameError> {
        format!("{}{suffix}", self.0).parse()
    }
}

impl FromStr for RunId {
    type Err = NameError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        check_name("run id", s)?;
        Ok(Self(s.to_string()))
    }
}

impl fmt::Display for RunId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl Serialize for RunId {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.0)
    }
}

impl<'de> Deserialize<'de> for RunId {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_id_is_letters_digits_underscores_and_dashes() {
        for good in ["a", "1f2e3d", "run_7-b", &"x".repeat(MAX_NAME_LEN)] {
            assert_eq!(
                good.parse::<RunId>().map(|r| r.to_string()),
                Ok(good.into())
            );
        }
        for bad in [
            "",
            "../h0",
            "/etc",
            "a/b",
            "..",
            ".",
            "a b",
            "a*",
            "a$",
            "**",
            "é",
            "a\0b",
            "a\n",
            &"x".repeat(MAX_NAME_LEN + 1),
        ] {
            let e = bad.parse::<RunId>().expect_err(bad);
            assert_eq!(e.kind, "run id");
            assert!(!e.to_string().contains('\n'), "{e}");
        }
    }

    #[test]
    fn a_long_or_strange_name_is_shown_short_and_escaped() {
        let e = format!("{}\n", "y".repeat(5000))
            .parse::<RunId>()
            .unwrap_err();
        assert!(e.to_string().len() < 120, "{e}");
        let e = "a\u{1b}[31m".parse::<RunId>().unwrap_err();
        assert!(!e.to_string().contains('\u{1b}'), "{e}");
    }

    #[test]
    fn a_suffix_keeps_the_form() {
        let id: RunId = "r1".parse().unwrap();
        assert_eq!(id.with_suffix("h3").unwrap().as_str(), "r1h3");
        assert!(id.with_suffix("/../x").is_err());
        assert!(id.with_suffix(&"h".repeat(MAX_NAME_LEN)).is_err());
    }

    #[test]
    fn a_run_id_goes_through_serde_only_in_its_form() {
        let id: RunId = serde_json::from_str("\"abc\"").unwrap();
        assert_eq!(serde_json::to_string(&id).unwrap(), "\"abc\"");
        let e = serde_json::from_str::<RunId>("\"../x\"").unwrap_err();
        assert!(e.to_string().contains("run id"), "{e}");
    }
}
