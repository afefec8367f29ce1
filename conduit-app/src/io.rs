//! Text for the user on stdout and stderr. A closed pipe (`conduit ... | head`) is not an error
//! of the run: what cannot be written is dropped and the program goes on to its normal end,
//! instead of the panic of `print!`.

use std::io::Write;

/// Writes `text` to stdout; a closed or failing stdout is ignored.
pub fn out(text: &str) {
    let mut stdout = std::io::stdout().lock();
    let _ = stdout.write_all(text.as_bytes());
    let _ = stdout.flush();
}

/// Writes `text` to stderr; a closed or failing stderr is ignored.
pub fn err(text: &str) {
    let _ = std::io::stderr().lock().write_all(text.as_bytes());
}

/// At most `limit` characters of `text` (user input echoed in a message), with how much was cut.
pub fn truncated(text: &str, limit: usize) -> String {
    match text.char_indices().nth(limit) {
        None => text.to_string(),
        Some((cut, _)) => format!(
            "{}... ({} more characters)",
            &text[..cut],
            text[cut..].chars().count()
        ),
    }
}

/// `eprintln!` that ignores a closed stderr (see [`err`]).
#[macro_export]
macro_rules! errln {
    ($($arg:tt)*) => {
        $crate::io::err(&format!("{}\n", format_args!($($arg)*)))
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_input_is_cut_with_a_count() {
        assert_eq!(truncated("abc", 5), "abc");
        assert_eq!(truncated("abcdefgh", 3), "abc... (5 more characters)");
    }
}
