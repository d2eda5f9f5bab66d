//! Error text for users: [`chain_text`], an error's message and every cause's, printed once
//! each. Every crate that turns an error into a message (the rig's run reports, the Python
//! module, campaign sweeps) uses it, so that a wrapper whose `Display` gives its own context
//! only still shows the cause.

/// The whole chain of `e`: its message, then each source's, joined by ": " (what `anyhow`'s
/// `{:#}` shows, as the CLI prints).
///
/// ```
/// #[derive(Debug)]
/// struct Reading(std::io::Error);
/// impl std::fmt::Display for Reading {
///     fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
///         f.write_str("reading run.ron")
///     }
/// }
/// impl std::error::Error for Reading {
///     fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
///         Some(&self.0)
///     }
/// }
/// let e = Reading(std::io::Error::other("disk full"));
/// assert_eq!(smartbridge::chain_text(&e), "reading run.ron: disk full");
/// ```
pub fn chain_text(e: &(dyn std::error::Error + 'static)) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text.push_str(": ");
        text.push_str(&c.to_string());
        cause = c.source();
    }
    text
}

#[cfg(test)]
mod tests {
    use super::chain_text;

    /// A wrapper with its own context only, the cause as its source.
    #[derive(Debug)]
    struct Opening(String, std::io::Error);

    impl std::fmt::Display for Opening {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "opening {}", self.0)
        }
    }

    impl std::error::Error for Opening {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            Some(&self.1)
        }
    }

    #[test]
    fn the_context_then_each_cause_once() {
        let path = "/nonexistent/chain_text/missing.ron";
        let io = std::fs::File::open(path).unwrap_err();
        let os = io.to_string();
        let text = chain_text(&Opening(path.into(), io));
        assert_eq!(text, format!("opening {path}: {os}"));
        assert_eq!(text.matches(&os).count(), 1);
    }
}
