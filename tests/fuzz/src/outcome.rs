//! The harness's "path" proxy: a hash of what a parser returned, with the numbers and quoted
//! values taken out of error messages, so "field of 9 bytes, 3 left" and "field of 70 bytes,
//! 1 left" are one outcome and "field ... has no '='" another. Distinct outcomes count distinct
//! ways a parser ended, a lower bound on the paths taken; it is not edge coverage.

use std::hash::{DefaultHasher, Hash, Hasher};

/// One result class of a target on one input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Outcome(pub u64);

/// The outcome of a success, `what` naming its shape (e.g. "ok/colour").
pub fn ok(what: &str) -> Outcome {
    key("ok", what)
}

/// The outcome of an error: its stable code (0 for the String errors) and its message.
pub fn err(code: u32, message: &str) -> Outcome {
    key(&format!("err/{code}"), &normalise(message))
}

/// A `Result<_, String>` parser's outcome, `tag` naming the success.
pub fn of_string<T>(r: &Result<T, String>, tag: &str) -> Outcome {
    match r {
        Ok(_) => ok(tag),
        Err(e) => err(0, e),
    }
}

fn key(kind: &str, what: &str) -> Outcome {
    let mut h = DefaultHasher::new();
    (kind, what).hash(&mut h);
    Outcome(h.finish())
}

/// The message with digit runs as `#`, quoted (" or `), `{...}`, `[...]` and `<...>` spans as `…`, and file paths
/// (which carry the per-process temp name) dropped.
pub fn normalise(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut chars = message.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '0'..='9' => {
                while chars.peek().is_some_and(|d| d.is_ascii_digit() || *d == '.') {
                    chars.next();
                }
                out.push('#');
            }
            '"' | '`' | '[' | '{' | '<' => {
                let close = match c {
                    '"' | '`' => c,
                    '[' => ']',
                    '<' => '>',
                    _ => '}',
                };
                let mut escaped = false;
                for d in chars.by_ref() {
                    if escaped {
                        escaped = false;
                    } else if d == '\\' && close == '"' {
                        escaped = true;
                    } else if d == close {
                        break;
                    }
                }
                out.push('…');
            }
            '/' if out.ends_with(' ') || out.is_empty() => {
                while chars.peek().is_some_and(|d| !d.is_whitespace() && *d != ':') {
                    chars.next();
                }
                out.push('…');
            }
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_and_quotes_do_not_split_outcomes_but_words_do() {
        assert_eq!(err(0, "field of 9 bytes, 3 left"), err(0, "field of 70 bytes, 1 left"));
        assert_eq!(err(0, "field \"a\" has no '='"), err(0, "field \"xyz=\\\"\" has no '='"));
        assert_ne!(err(0, "field of 9 bytes, 3 left"), err(0, "field \"a\" has no '='"));
        assert_ne!(err(810, "x"), err(811, "x"));
        assert_eq!(normalise("/dev/shm/f-12.bag: bad"), "…: bad");
        assert_eq!(err(0, "expected <value>, found <x y>"), err(0, "expected <data>, found <>"));
        assert_ne!(ok("a"), ok("b"));
    }
}
