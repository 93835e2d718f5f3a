//! Where myopilot keeps a user's files, by the XDG Base Directory spec, looked up in one place:
//! the keymap under [`config_dir`], the console's log under [`state_dir`].

use std::ffi::OsString;
use std::path::PathBuf;

/// myopilot's config folder: `$XDG_CONFIG_HOME/myopilot`, else `$HOME/.config/myopilot`;
/// `None` without either.
pub fn config_dir() -> Option<PathBuf> {
    own_folder(std::env::var_os("XDG_CONFIG_HOME"), ".config")
}

/// myopilot's state folder (logs): `$XDG_STATE_HOME/myopilot`, else
/// `$HOME/.local/state/myopilot`; `None` without either.
pub fn state_dir() -> Option<PathBuf> {
    own_folder(std::env::var_os("XDG_STATE_HOME"), ".local/state")
}

fn own_folder(xdg: Option<OsString>, under_home: &str) -> Option<PathBuf> {
    base(xdg, std::env::var_os("HOME"), under_home).map(|b| b.join("myopilot"))
}

/// The spec's rule: the variable when it is an absolute path (a relative or empty one is
/// ignored), else `under_home` in a non-empty `$HOME`.
fn base(xdg: Option<OsString>, home: Option<OsString>, under_home: &str) -> Option<PathBuf> {
    xdg.map(PathBuf::from)
        .filter(|p| p.is_absolute())
        .or_else(|| {
            home.filter(|h| !h.is_empty())
                .map(|h| PathBuf::from(h).join(under_home))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn os(s: &str) -> Option<OsString> {
        Some(s.into())
    }

    #[test]
    fn an_absolute_xdg_variable_wins_else_home() {
        let p = |xdg, home| base(xdg, home, ".local/state");
        assert_eq!(p(os("/x/state"), os("/home/a")), Some("/x/state".into()));
        assert_eq!(p(None, os("/home/a")), Some("/home/a/.local/state".into()));
        // The spec: a relative or empty value is ignored.
        assert_eq!(
            p(os("rel"), os("/home/a")),
            Some("/home/a/.local/state".into())
        );
        assert_eq!(
            p(os(""), os("/home/a")),
            Some("/home/a/.local/state".into())
        );
        assert_eq!(p(os("rel"), None), None);
        assert_eq!(p(None, os("")), None);
        assert_eq!(
            own_folder(os("/x/config"), ".config"),
            Some("/x/config/myopilot".into())
        );
    }
}
