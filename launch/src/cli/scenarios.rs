use swarmhunt_shared::scenario::BUILTIN;

use super::CliError;

/// Prints each built-in scenario with the first line of its leading comment.
pub fn list() -> Result<(), CliError> {
    for (name, text) in BUILTIN {
        let about = text
            .lines()
            .find_map(|l| l.strip_prefix("# "))
            .unwrap_or("");
        crate::cli::say!("{name:<15} {about}");
    }
    Ok(())
}
