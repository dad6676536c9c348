//! `[agents]` and `--agent`: processes of the user's own in an agent's slot. A command is split
//! into words as a POSIX shell would (quotes, backslashes) and run without a shell, so nothing in
//! it is expanded or interpreted.

/// The words of `command`: the program and its arguments. Empty or unbalanced quoting is an
/// error, said in words for the one line that names the key.
pub fn command_words(command: &str) -> Result<Vec<String>, String> {
    let words = shlex::split(command)
        .ok_or_else(|| format!("cannot split {command:?} into words (an unclosed quote?)"))?;
    if words.is_empty() {
        return Err("the command is empty".into());
    }
    Ok(words)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_are_split_as_a_shell_would_without_expanding_anything() {
        assert_eq!(
            command_words("python3 'my hunter.py' --gain=2 $HOME").expect("words"),
            ["python3", "my hunter.py", "--gain=2", "$HOME"]
        );
        assert!(command_words("   ").is_err());
        assert!(command_words("python3 'open").is_err());
    }
}
