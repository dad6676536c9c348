use swarmhunt_shared::scenario::BUILTIN;

use super::CliError;

/// Prints each built-in scenario with the first sentence of its leading comment.
pub fn list() -> Result<(), CliError> {
    for (name, text) in BUILTIN {
        crate::cli::say!("{name:<15} {}", about(text));
    }
    Ok(())
}

/// The first sentence of the comment a scenario file starts with, whole even when it runs over
/// several lines (the first line alone stops mid-sentence).
fn about(text: &str) -> String {
    let comment: Vec<&str> = text
        .lines()
        .map_while(|l| l.strip_prefix('#'))
        .map(str::trim)
        .collect();
    let comment = comment.join(" ");
    let bytes = comment.as_bytes();
    // A full stop ends the sentence at the end, or before a space and a capital letter
    // (`Fig. 21` and `0.3 m/s` go on).
    let end = (0..bytes.len()).find(|&i| {
        bytes[i] == b'.'
            && (i + 1 == bytes.len()
                || (bytes[i + 1] == b' ' && bytes.get(i + 2).is_some_and(u8::is_ascii_uppercase)))
    });
    match end {
        Some(i) => comment[..=i].to_string(),
        None => comment,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_description_is_a_whole_sentence() {
        for (name, text) in BUILTIN {
            let about = about(text);
            assert!(about.len() > 20, "{name}: {about:?}");
            assert!(about.ends_with('.'), "{name} ends mid-sentence: {about:?}");
            assert!(!about.contains("  "), "{name}: {about:?}");
        }
    }

    #[test]
    fn the_first_sentence_runs_over_lines_and_stops_at_its_full_stop() {
        let text = "# One sentence that goes\n# on. Then another.\nname = \"x\"\n# not this\n";
        assert_eq!(about(text), "One sentence that goes on.");
        assert_eq!(about("# Fig. 21: at 0.3 m/s.\n"), "Fig. 21: at 0.3 m/s.");
        assert_eq!(about("name = \"x\"\n"), "");
    }
}
