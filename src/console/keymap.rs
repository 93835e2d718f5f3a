//! Key bindings: the shipped `keymaps/default.toml` (compiled in), with a user file laid over
//! it key by key. One table per screen (`[global]`, `[operate]`, `[calibrate]`, `[replay]`,
//! `[help]`), each `"key" = "action"`; a screen's table is looked up first, then `[global]`.
//! `"none"` as the action unbinds a default key. The key bound to `stop` in `[global]` cannot
//! be rebound by a screen, so the stop works everywhere; a screen that unbinds it (`"none"`)
//! lets the `[global]` stop through, so any key can become the stop.
//!
//! Key syntax: a character (`q`, `Q`, `?`, `[`), or a name (`esc enter tab backtab space
//! backspace delete insert left right up down home end pageup pagedown f1`…`f12`), with
//! `ctrl-` / `alt-` / `shift-` prefixes (`ctrl-c`). Case matters for characters only.

use super::action::Action;
use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use std::collections::BTreeMap;
use std::path::Path;

/// The shipped default keymap.
pub const DEFAULT_KEYMAP: &str = include_str!("../../keymaps/default.toml");

/// The screens (keymap tables).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Scope {
    /// Every screen.
    Global,
    /// Operate.
    Operate,
    /// Calibrate.
    Calibrate,
    /// Replay and annotate.
    Replay,
    /// The help overlay.
    Help,
    /// A picker overlay (profiles, sessions, serial ports).
    Picker,
}

impl Scope {
    /// All scopes, table order.
    pub const ALL: [Scope; 6] = [
        Scope::Global,
        Scope::Operate,
        Scope::Calibrate,
        Scope::Replay,
        Scope::Help,
        Scope::Picker,
    ];

    /// The TOML table name.
    pub fn table(self) -> &'static str {
        match self {
            Scope::Global => "global",
            Scope::Operate => "operate",
            Scope::Calibrate => "calibrate",
            Scope::Replay => "replay",
            Scope::Help => "help",
            Scope::Picker => "picker",
        }
    }
}

/// One key with its modifiers, normalised (no SHIFT on characters: `Q` is the shifted key).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Key {
    code: KeyCodeOrd,
    ctrl: bool,
    alt: bool,
    shift: bool,
}

/// KeyCode with an order (for sorted help lists).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
enum KeyCodeOrd {
    Char(char),
    F(u8),
    Named(u8),
}

const NAMES: [(&str, KeyCode); 15] = [
    ("esc", KeyCode::Esc),
    ("enter", KeyCode::Enter),
    ("tab", KeyCode::Tab),
    ("backtab", KeyCode::BackTab),
    ("space", KeyCode::Char(' ')),
    ("backspace", KeyCode::Backspace),
    ("delete", KeyCode::Delete),
    ("insert", KeyCode::Insert),
    ("left", KeyCode::Left),
    ("right", KeyCode::Right),
    ("up", KeyCode::Up),
    ("down", KeyCode::Down),
    ("home", KeyCode::Home),
    ("end", KeyCode::End),
    ("pageup", KeyCode::PageUp),
];

fn named_index(code: KeyCode) -> Option<u8> {
    if code == KeyCode::PageDown {
        return Some(100);
    }
    NAMES.iter().position(|(_, c)| *c == code).map(|i| i as u8)
}

impl Key {
    /// From a terminal key event (None for keys the console does not bind).
    pub fn from_event(e: &KeyEvent) -> Option<Key> {
        let ctrl = e.modifiers.contains(KeyModifiers::CONTROL);
        let alt = e.modifiers.contains(KeyModifiers::ALT);
        let mut shift = e.modifiers.contains(KeyModifiers::SHIFT);
        let code = match e.code {
            KeyCode::Char(' ') => KeyCodeOrd::Named(4),
            KeyCode::Char(c) => {
                shift = false;
                // Terminals report ctrl-letters in either case.
                KeyCodeOrd::Char(if ctrl { c.to_ascii_lowercase() } else { c })
            }
            KeyCode::F(n) => KeyCodeOrd::F(n),
            KeyCode::BackTab => {
                shift = false;
                KeyCodeOrd::Named(3)
            }
            other => KeyCodeOrd::Named(named_index(other)?),
        };
        Some(Key {
            code,
            ctrl,
            alt,
            shift,
        })
    }

    /// Parse the keymap syntax.
    pub fn parse(s: &str) -> Result<Key, String> {
        let mut rest = s;
        let (mut ctrl, mut alt, mut shift) = (false, false, false);
        loop {
            let lower = rest.to_ascii_lowercase();
            if rest.len() > 5 && lower.starts_with("ctrl-") {
                ctrl = true;
                rest = &rest[5..];
            } else if rest.len() > 4 && lower.starts_with("alt-") {
                alt = true;
                rest = &rest[4..];
            } else if rest.len() > 6 && lower.starts_with("shift-") {
                shift = true;
                rest = &rest[6..];
            } else {
                break;
            }
        }
        let mut chars = rest.chars();
        let code = match (chars.next(), chars.next()) {
            (Some(c), None) if !c.is_control() && c != ' ' => {
                shift = false;
                KeyCodeOrd::Char(if ctrl { c.to_ascii_lowercase() } else { c })
            }
            _ => {
                let lower = rest.to_ascii_lowercase();
                if lower == "pagedown" {
                    KeyCodeOrd::Named(100)
                } else if let Some(i) = NAMES.iter().position(|(n, _)| *n == lower) {
                    if lower == "tab" && shift {
                        shift = false;
                        KeyCodeOrd::Named(3)
                    } else {
                        KeyCodeOrd::Named(i as u8)
                    }
                } else if let Some(n) = lower
                    .strip_prefix('f')
                    .and_then(|n| n.parse::<u8>().ok())
                    .filter(|n| (1..=12).contains(n))
                {
                    KeyCodeOrd::F(n)
                } else {
                    return Err(format!("`{s}` is not a key name"));
                }
            }
        };
        Ok(Key {
            code,
            ctrl,
            alt,
            shift,
        })
    }

    /// The key as a terminal event (for scripts).
    pub fn to_event(self) -> KeyEvent {
        let code = match self.code {
            KeyCodeOrd::Char(c) => KeyCode::Char(c),
            KeyCodeOrd::F(n) => KeyCode::F(n),
            KeyCodeOrd::Named(100) => KeyCode::PageDown,
            KeyCodeOrd::Named(i) => NAMES[i as usize].1,
        };
        let mut m = KeyModifiers::NONE;
        if self.ctrl {
            m |= KeyModifiers::CONTROL;
        }
        if self.alt {
            m |= KeyModifiers::ALT;
        }
        if self.shift {
            m |= KeyModifiers::SHIFT;
        }
        KeyEvent::new(code, m)
    }
}

impl Key {
    /// The key as the screens' sentences name it ("Enter starts", "←/→ move", "F1 goes to
    /// Operate"): arrows as arrows, named and function keys capitalised, characters as they
    /// are; with modifiers, the keymap's own spelling (`ctrl-x`).
    pub fn prose(self) -> String {
        if self.ctrl || self.alt || self.shift {
            return self.to_string();
        }
        match self.code {
            KeyCodeOrd::Char(c) => c.to_string(),
            KeyCodeOrd::F(n) => format!("F{n}"),
            KeyCodeOrd::Named(_) => match self.to_string().as_str() {
                "left" => "←".into(),
                "right" => "→".into(),
                "up" => "↑".into(),
                "down" => "↓".into(),
                name => {
                    let mut c = name.chars();
                    c.next()
                        .map(|f| f.to_uppercase().chain(c).collect())
                        .unwrap_or_default()
                }
            },
        }
    }
}

impl std::fmt::Display for Key {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.ctrl {
            write!(f, "ctrl-")?;
        }
        if self.alt {
            write!(f, "alt-")?;
        }
        if self.shift {
            write!(f, "shift-")?;
        }
        match self.code {
            KeyCodeOrd::Char(c) => write!(f, "{c}"),
            KeyCodeOrd::F(n) => write!(f, "f{n}"),
            KeyCodeOrd::Named(100) => write!(f, "pagedown"),
            KeyCodeOrd::Named(i) => write!(f, "{}", NAMES[i as usize].0),
        }
    }
}

/// A keymap file that cannot be used: the file, the line, and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}{}: {message}", at_line(*.line))]
pub struct KeymapError {
    /// The file.
    pub path: String,
    /// 1-based line (0 when the file could not be read).
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

/// The bindings in force.
#[derive(Debug, Clone, PartialEq)]
pub struct Keymap {
    tables: BTreeMap<Scope, BTreeMap<Key, Option<Action>>>,
    // None: unbound on purpose (`"none"`), which also hides the [global] binding.
}

/// A key as a TOML key: bare where TOML allows it (`x`, `ctrl-c`), quoted otherwise (`"?"`).
fn toml_key(k: Key) -> String {
    let text = k.to_string();
    if text
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        text
    } else {
        format!("{text:?}")
    }
}

/// `:LINE` for a 1-based line, nothing for 0 (no line: the file could not be read).
fn at_line(line: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(":{line}")
    }
}

type RawTables = BTreeMap<String, BTreeMap<toml::Spanned<String>, toml::Spanned<String>>>;

fn line_at(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

impl Keymap {
    /// The shipped default keymap.
    pub fn default_keymap() -> Keymap {
        let mut k = Keymap {
            tables: BTreeMap::new(),
        };
        // The shipped file is tested (`tests` below); should it ever fail, an empty keymap with
        // the stop and quit bound keeps the console usable.
        if k.overlay(DEFAULT_KEYMAP, "keymaps/default.toml").is_err() {
            let g = k.tables.entry(Scope::Global).or_default();
            if let (Ok(s), Ok(q)) = (Key::parse("space"), Key::parse("ctrl-c")) {
                g.insert(s, Some(Action::Stop));
                g.insert(q, Some(Action::Quit));
            }
        }
        k
    }

    /// The default keymap with the user file at `path` laid over it.
    pub fn load_with_user(path: &Path) -> Result<Keymap, KeymapError> {
        let text = std::fs::read_to_string(path).map_err(|e| KeymapError {
            path: path.display().to_string(),
            line: 0,
            message: e.to_string(),
        })?;
        let mut k = Keymap::default_keymap();
        k.overlay(&text, &path.display().to_string())?;
        Ok(k)
    }

    /// The actions that had a key in `before` and have none here, by name: what an overlay
    /// left unreachable by binding their keys to something else (said at start, not refused:
    /// an operator may mean it).
    pub fn unbound_by(&self, before: &Keymap) -> Vec<Action> {
        let mut lost: Vec<Action> = Scope::ALL
            .into_iter()
            .flat_map(|scope| {
                before
                    .bindings(scope)
                    .into_iter()
                    .map(move |(_, action)| (scope, action))
            })
            .filter(|(scope, action)| self.key_for(*scope, *action).is_none())
            .map(|(_, action)| action)
            .collect();
        lost.sort_by_key(|a| a.name());
        lost.dedup();
        lost
    }

    /// Lay the bindings in `text` over these; `name` is used in errors. Nothing changes on
    /// error.
    pub fn overlay(&mut self, text: &str, name: &str) -> Result<(), KeymapError> {
        let err = |line: usize, message: String| KeymapError {
            path: name.to_string(),
            line,
            message,
        };
        let raw: RawTables = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| line_at(text, s.start)).unwrap_or(1);
            // toml says "duplicate key" without the key: the line names it.
            let key = text
                .lines()
                .nth(line.saturating_sub(1))
                .and_then(|l| l.split_once('='))
                .map(|(k, _)| k.trim().trim_matches('"'))
                .filter(|k| !k.is_empty() && e.message().starts_with("duplicate key"));
            match key {
                Some(k) => err(line, format!("{} `{k}`", e.message())),
                None => err(line, e.message().to_string()),
            }
        })?;
        let mut next = self.tables.clone();
        for (table, entries) in &raw {
            let scope = Scope::ALL
                .into_iter()
                .find(|s| s.table() == table)
                .ok_or_else(|| {
                    let line = entries
                        .keys()
                        .next()
                        .map(|k| line_at(text, k.span().start).saturating_sub(1).max(1))
                        .unwrap_or(1);
                    err(
                        line,
                        format!(
                            "unknown table [{table}] (tables: global, operate, calibrate, replay, help, picker)"
                        ),
                    )
                })?;
            let mut seen: BTreeMap<Key, usize> = BTreeMap::new();
            let mut in_order: Vec<_> = entries.iter().collect();
            in_order.sort_by_key(|(k, _)| k.span().start);
            for (key_text, action_text) in in_order {
                let line = line_at(text, key_text.span().start);
                let key = Key::parse(key_text.get_ref()).map_err(|m| err(line, m))?;
                if let Some(first) = seen.insert(key, line) {
                    return Err(err(
                        line,
                        format!("key `{key}` is bound twice in [{table}] (first on line {first})"),
                    ));
                }
                let t = next.entry(scope).or_default();
                if action_text.get_ref() == "none" {
                    if scope == Scope::Global {
                        t.remove(&key);
                    } else {
                        t.insert(key, None);
                    }
                    continue;
                }
                let action = Action::from_name(action_text.get_ref()).ok_or_else(|| {
                    err(line, format!("unknown action `{}`", action_text.get_ref()))
                })?;
                t.insert(key, Some(action));
            }
        }
        // The stop key must stay the stop everywhere. A screen that unbinds it (`"none"`)
        // frees it there: the [global] stop shows through.
        let stops: Vec<Key> = next
            .get(&Scope::Global)
            .map(|g| {
                g.iter()
                    .filter(|(_, a)| **a == Some(Action::Stop))
                    .map(|(k, _)| *k)
                    .collect()
            })
            .unwrap_or_default();
        if stops.is_empty() {
            return Err(err(1, "no key is bound to `stop` in [global]".into()));
        }
        for (scope, t) in next.iter_mut() {
            if *scope != Scope::Global {
                t.retain(|k, a| a.is_some() || !stops.contains(k));
            }
        }
        for (scope, t) in &next {
            for s in &stops {
                if let Some(a) = t.get(s).filter(|a| **a != Some(Action::Stop)) {
                    let a = a.map(|a| a.name()).unwrap_or_else(|| "none".into());
                    let line = raw
                        .get(scope.table())
                        .and_then(|e| {
                            e.keys()
                                .find(|k| Key::parse(k.get_ref()).ok() == Some(*s))
                                .map(|k| line_at(text, k.span().start))
                        })
                        .unwrap_or(1);
                    return Err(err(
                        line,
                        format!(
                            "`{s}` is the stop key; [{}] cannot bind it to `{a}` (unbind it there with {} = \"none\")",
                            scope.table(),
                            toml_key(*s),
                        ),
                    ));
                }
            }
        }
        self.tables = next;
        Ok(())
    }

    /// The action of `key` on `scope` (its table, then global).
    pub fn action(&self, scope: Scope, key: Key) -> Option<Action> {
        match self.tables.get(&scope).and_then(|t| t.get(&key)) {
            Some(bound) => *bound,
            None => self
                .tables
                .get(&Scope::Global)
                .and_then(|t| t.get(&key))
                .copied()
                .flatten(),
        }
    }

    /// The action of `key` while an overlay (a picker, the help) owns the keyboard: its own
    /// table only, so no key reaches the screen behind it, besides the stop and the terminal's
    /// ctrl-c quit, which act everywhere (stopping must always work).
    pub fn overlay_action(&self, scope: Scope, key: Key) -> Option<Action> {
        if let Some(bound) = self.tables.get(&scope).and_then(|t| t.get(&key)) {
            return *bound;
        }
        match self.action(Scope::Global, key) {
            Some(Action::Stop) => Some(Action::Stop),
            Some(Action::Quit) if Key::parse("ctrl-c").ok() == Some(key) => Some(Action::Quit),
            _ => None,
        }
    }

    /// A key that does `action` while an overlay's `scope` owns the keyboard (see
    /// [`Keymap::overlay_action`]), for its hints: the one [`Keymap::key_for`] names when it acts
    /// there, else ctrl-c for the quit.
    pub fn overlay_key_for(&self, scope: Scope, action: Action) -> Option<Key> {
        let acts = |k: &Key| self.overlay_action(scope, *k) == Some(action);
        self.key_for(scope, action).filter(acts).or_else(|| {
            Key::parse("ctrl-c")
                .ok()
                .filter(|k| action == Action::Quit && acts(k))
        })
    }

    /// Bindings of one table, sorted by key.
    pub fn bindings(&self, scope: Scope) -> Vec<(Key, Action)> {
        self.tables
            .get(&scope)
            .map(|t| t.iter().filter_map(|(k, a)| a.map(|a| (*k, a))).collect())
            .unwrap_or_default()
    }

    /// A key (in the scope's table, then global) bound to `action`, for hints: plain keys
    /// before ones with modifiers.
    pub fn key_for(&self, scope: Scope, action: Action) -> Option<Key> {
        self.key_ranked(scope, action, |k| k.ctrl || k.alt || k.shift)
    }

    /// Like [`Keymap::key_for`], but a key that is not a plain character first (`f1` before
    /// `1`): one that acts even where a text field takes characters, for sentences that name
    /// a key to leave a screen by.
    pub fn command_key_for(&self, scope: Scope, action: Action) -> Option<Key> {
        self.key_ranked(scope, action, |k| matches!(k.code, KeyCodeOrd::Char(_)))
    }

    /// The key bound to `action` in the scope's table, then global, with the lowest `rank`
    /// (then the lowest key).
    fn key_ranked<R: Ord>(
        &self,
        scope: Scope,
        action: Action,
        rank: impl Fn(&Key) -> R,
    ) -> Option<Key> {
        let find = |s: Scope| {
            self.tables.get(&s).and_then(|t| {
                t.iter()
                    .filter(|(_, a)| **a == Some(action))
                    .map(|(k, _)| *k)
                    .min_by_key(|k| (rank(k), *k))
            })
        };
        find(scope).or_else(|| find(Scope::Global))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_keymap_loads_and_binds_the_essentials() {
        let mut k = Keymap {
            tables: BTreeMap::new(),
        };
        k.overlay(DEFAULT_KEYMAP, "keymaps/default.toml").unwrap();
        let space = Key::parse("space").unwrap();
        for scope in Scope::ALL {
            assert_eq!(k.action(scope, space), Some(Action::Stop), "{scope:?}");
        }
        assert_eq!(
            k.action(Scope::Operate, Key::parse("q").unwrap()),
            Some(Action::Quit)
        );
        assert_eq!(
            k.action(Scope::Replay, Key::parse("ctrl-c").unwrap()),
            Some(Action::Quit)
        );
        // Every user-facing action is reachable from some screen.
        let bound: Vec<Action> = Scope::ALL
            .iter()
            .flat_map(|s| k.bindings(*s).into_iter().map(|(_, a)| a))
            .collect();
        for a in [
            Action::ToggleArm,
            Action::ToggleRecording,
            Action::Help,
            Action::PlayPause,
            Action::MarkSpan,
            Action::SaveLabels,
            Action::ExportLabels,
            Action::StartTake,
            Action::NextPlatform,
        ] {
            assert!(bound.contains(&a), "{a:?} has no key");
        }
    }

    #[test]
    fn key_syntax_round_trips() {
        for s in [
            "q", "Q", "?", "ctrl-c", "alt-x", "space", "esc", "f5", "pagedown", "backtab",
        ] {
            let k = Key::parse(s).unwrap();
            assert_eq!(k.to_string(), s);
            assert_eq!(Key::from_event(&k.to_event()), Some(k), "{s}");
        }
        assert_eq!(
            Key::parse("shift-tab").unwrap(),
            Key::parse("backtab").unwrap()
        );
        assert_eq!(Key::parse("ctrl-C").unwrap(), Key::parse("ctrl-c").unwrap());
        assert!(Key::parse("f13").is_err());
        assert!(Key::parse("hyper-x").is_err());
    }

    #[test]
    fn an_overlay_that_rebinds_an_actions_only_key_says_it_lost_it() {
        let default = Keymap::default_keymap();
        assert!(default.unbound_by(&default).is_empty());
        let mut k = Keymap::default_keymap();
        k.overlay("[global]\no = \"next_platform\"\np = \"none\"\n", "k.toml")
            .expect("overlay");
        assert_eq!(k.unbound_by(&default), [Action::PickProfile]);
    }

    #[test]
    fn bad_user_files_name_the_line() {
        let cases = [
            (
                "[operate]\nx = \"fly_away\"\n",
                2,
                "unknown action `fly_away`",
            ),
            ("[operate]\n\"ctrl-zz\" = \"quit\"\n", 2, "not a key name"),
            (
                "[operate]\nx = \"quit\"\nx = \"help\"\n",
                3,
                "duplicate key `x`",
            ),
            (
                "[replay]\n\"ctrl-c\" = \"help\"\n\"Ctrl-C\" = \"quit\"\n",
                3,
                "bound twice",
            ),
            ("[operate]\nspace = \"help\"\n", 2, "is the stop key"),
            (
                "[global]\nspace = \"none\"\n",
                1,
                "no key is bound to `stop`",
            ),
            ("[nope]\nx = \"quit\"\n", 1, "unknown table"),
            ("[operate]\nx = \"char\"\n", 2, "unknown action `char`"),
        ];
        for (text, line, needle) in cases {
            let mut k = Keymap::default_keymap();
            let before = k.clone();
            let e = k.overlay(text, "user.toml").unwrap_err();
            assert_eq!(e.line, line, "{text:?}: {e}");
            assert!(e.to_string().contains(needle), "{text:?}: {e}");
            assert!(e.to_string().starts_with("user.toml:"));
            assert_eq!(k, before, "nothing changes on error");
        }
    }

    #[test]
    fn a_key_unbound_on_every_screen_can_become_the_stop() {
        // `x` is a replay key in the shipped file: bound there, it cannot be the stop…
        let mut k = Keymap::default_keymap();
        let x = Key::parse("x").unwrap();
        assert!(k.action(Scope::Replay, x).is_some());
        let e = k
            .overlay("[global]\nx = \"stop\"\n", "user.toml")
            .unwrap_err();
        assert!(e.to_string().contains("is the stop key"), "{e}");
        assert!(e.to_string().contains("x = \"none\""), "{e}");
        // …unbound there, it is the stop on every screen.
        let freed: String = Scope::ALL
            .iter()
            .filter(|s| **s != Scope::Global)
            .filter(|s| k.tables.get(s).is_some_and(|t| t.contains_key(&x)))
            .map(|s| format!("[{}]\nx = \"none\"\n", s.table()))
            .collect();
        assert!(freed.contains("[replay]"), "{freed}");
        k.overlay(&format!("[global]\nx = \"stop\"\n{freed}"), "user.toml")
            .unwrap();
        for scope in Scope::ALL {
            assert_eq!(k.action(scope, x), Some(Action::Stop), "{scope:?}");
        }
        // The old stop (space) still is one too.
        let space = Key::parse("space").unwrap();
        assert_eq!(k.action(Scope::Replay, space), Some(Action::Stop));
    }

    #[test]
    fn an_unreadable_file_names_no_line() {
        let e = Keymap::load_with_user(Path::new("/nonexistent/keymap.toml")).unwrap_err();
        assert_eq!(e.line, 0);
        let text = e.to_string();
        assert!(text.starts_with("/nonexistent/keymap.toml: "), "{text}");
        assert!(!text.contains(":0:"), "{text}");
    }

    #[test]
    fn a_user_overlay_changes_only_its_keys() {
        let mut k = Keymap::default_keymap();
        k.overlay("[operate]\nz = \"help\"\na = \"none\"\n", "u")
            .unwrap();
        assert_eq!(
            k.action(Scope::Operate, Key::parse("z").unwrap()),
            Some(Action::Help)
        );
        assert_eq!(k.action(Scope::Operate, Key::parse("a").unwrap()), None);
        assert_eq!(
            k.action(Scope::Operate, Key::parse("q").unwrap()),
            Some(Action::Quit)
        );
    }
}
