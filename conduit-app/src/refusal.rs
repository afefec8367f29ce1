//! A refused input, as the user sees it: the message (echoed input cut short) and the key or
//! option responsible, also as one JSON object for `--json`.

use serde::Serialize;

/// Longest message printed; user input echoed inside a message beyond this is cut.
pub const MESSAGE_LIMIT: usize = 2000;

/// Why a command did not run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Refusal {
    /// Always false: nothing ran to be judged.
    pub passed: bool,
    /// Always true: this object is a refusal, not a report.
    pub refused: bool,
    /// What is wrong, and the allowed range.
    pub message: String,
    /// The option (`--n`) or scene key (`particles.disk[2].radius`) responsible, where one is.
    pub key: Option<String>,
}

impl Refusal {
    /// The refusal of an error returned by a command.
    pub fn from_error(e: &anyhow::Error) -> Self {
        let message = crate::io::truncated(&format!("{e:#}"), MESSAGE_LIMIT);
        let key = key_in(&message);
        Self {
            passed: false,
            refused: true,
            message,
            key,
        }
    }

    /// The refusal of a command line clap could not parse.
    pub fn from_clap(e: &clap::Error) -> Self {
        let rendered = e.render().to_string();
        let first = rendered
            .lines()
            .next()
            .unwrap_or("")
            .trim_start_matches("error: ");
        let key = match e.get(clap::error::ContextKind::InvalidArg) {
            Some(clap::error::ContextValue::String(s)) => {
                s.split_whitespace().next().map(str::to_string)
            }
            _ => key_in(first),
        };
        Self {
            passed: false,
            refused: true,
            message: crate::io::truncated(first, MESSAGE_LIMIT),
            key,
        }
    }

    /// One line of JSON.
    pub fn json_line(&self) -> String {
        serde_json::to_string(self).unwrap_or_else(|_| {
            "{\"passed\":false,\"refused\":true,\"message\":\"unencodable\",\"key\":null}".into()
        })
    }
}

/// The option (`--name`) or dotted scene key (`table.key`, `particles.disk[2].radius`) a message
/// is about: the first one followed by ` =` or ` is`, else the first one named at all (file names
/// are not keys).
pub fn key_in(message: &str) -> Option<String> {
    let is_key_char = |c: char| c.is_ascii_alphanumeric() || "_.[]-".contains(c);
    let looks_like_key = |w: &str| {
        let option = w.starts_with("--") && w[2..].starts_with(|c: char| c.is_ascii_lowercase());
        let file = [".toml", ".ckpt", ".json", ".csv", ".vti", ".png"]
            .iter()
            .any(|ext| w.ends_with(ext));
        let dotted = w.contains('.')
            && !file
            && w.split('.')
                .all(|p| !p.is_empty() && p.starts_with(|c: char| c.is_ascii_lowercase()));
        option || dotted
    };
    let mut words = Vec::new();
    let mut start = None;
    for (i, c) in message
        .char_indices()
        .chain(std::iter::once((message.len(), ' ')))
    {
        match (start, is_key_char(c) && i < message.len()) {
            (None, true) => start = Some(i),
            (Some(s), false) => {
                words.push((s, i));
                start = None;
            }
            _ => {}
        }
    }
    let candidates: Vec<(&str, &str)> = words
        .iter()
        .map(|&(s, e)| (message[s..e].trim_end_matches(['.', '-']), &message[e..]))
        .filter(|(w, _)| looks_like_key(w))
        .collect();
    candidates
        .iter()
        .find(|(_, rest)| rest.starts_with(" =") || rest.starts_with(" is "))
        .or(candidates.first())
        .map(|(w, _)| w.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_key_is_found_in_option_and_scene_messages() {
        assert_eq!(
            key_in("--n = 2 is out of range: at least 4").as_deref(),
            Some("--n")
        );
        assert_eq!(
            key_in("in scene file a.toml: particles.disk[2].radius = -1 is out of range")
                .as_deref(),
            Some("particles.disk[2].radius")
        );
        assert_eq!(key_in("nothing here at 0.5 m"), None);
        assert_eq!(
            key_in("particles.disk[0] and particles.disk[1] overlap").as_deref(),
            Some("particles.disk[0]")
        );
    }
}
