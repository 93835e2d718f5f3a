//! The pickers as a component: an overlay listing profiles, sessions, serial ports, gestures
//! (operator feedback) or armbands in range. [`open`] lists the entries (folder reads and the
//! serial ports, in [`listing`]: I/O, kept out of the view); [`Picker::update`] moves the
//! highlight, closes, or turns the chosen entry into an [`Effect`] the App carries out (a
//! load on the jobs channel, an armband, a port); [`view`] draws it.

pub mod listing;
pub mod view;

use super::action::Action;
use super::effect::Effect;
use crate::gesture::Gesture;
use std::path::{Path, PathBuf};

/// What a picker lists.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PickerKind {
    /// Profiles.
    Profile,
    /// Sessions to replay.
    Session,
    /// Serial ports for the radio.
    Port,
    /// The gesture the last event really was (operator feedback).
    Gesture,
    /// Myo armbands in range.
    Armband,
}

/// One entry of a picker.
#[derive(Debug, Clone, PartialEq)]
pub enum PickItem {
    /// The bundled demo profile.
    BundledProfile,
    /// A profile folder.
    ProfileDir(PathBuf),
    /// The bundled demo session.
    BundledSession,
    /// A session file.
    SessionFile(PathBuf),
    /// The practice (synthetic) armband, a source beside the sessions.
    PracticeArmband,
    /// A serial port.
    Port(String),
    /// A gesture.
    Gesture(Gesture),
    /// An armband, by the MAC (or system id) to connect to.
    Armband(String),
}

/// An open picker overlay.
#[derive(Debug, Clone, PartialEq)]
pub struct Picker {
    /// What it lists.
    pub kind: PickerKind,
    /// (label, item), in display order.
    pub items: Vec<(String, PickItem)>,
    /// The highlighted entry.
    pub selected: usize,
}

/// What opening a picker needs to know of the App.
pub struct ListCtx<'a> {
    /// Where profiles are (`profiles/`).
    pub profiles_dir: &'a Path,
    /// Where sessions are (`sessions/`).
    pub sessions_dir: &'a Path,
    /// The bundled demo profile's `profile.toml` (its copy in `profiles/demo` is listed once).
    pub bundled_profile_toml: &'a str,
    /// The last gesture recognised (feedback names what it really was; None: nothing yet).
    pub last_event: Option<Gesture>,
}

/// Open the picker `action` asks for (PickProfile, PickSession, PickPort, FeedbackName), its
/// entries listed now; or, when there is nothing to pick, the messages saying why.
pub fn open(action: Action, ctx: &ListCtx<'_>) -> Result<Picker, Vec<Effect>> {
    let (kind, items) = match action {
        Action::PickProfile => (
            PickerKind::Profile,
            listing::profiles(ctx.profiles_dir, ctx.bundled_profile_toml),
        ),
        Action::PickSession => (PickerKind::Session, listing::sessions(ctx.sessions_dir)),
        Action::FeedbackName => {
            let Some(last) = ctx.last_event else {
                return Err(vec![Effect::Say(
                    "no gesture recognised yet: nothing to give feedback on".into(),
                )]);
            };
            // The entry of what was recognised says so: the operator picks what it really was.
            let items = Gesture::ALL
                .into_iter()
                .map(|g| {
                    let label = if g == last {
                        format!("{}  (recognised as this)", g.label())
                    } else {
                        g.label().to_string()
                    };
                    (label, PickItem::Gesture(g))
                })
                .collect();
            (PickerKind::Gesture, items)
        }
        _ => {
            let mut said = Vec::new();
            let items = match listing::ports() {
                Ok(items) => items,
                Err(e) => {
                    said.push(Effect::Say(format!("cannot list serial ports: {e}")));
                    Vec::new()
                }
            };
            if items.is_empty() {
                said.push(Effect::Say(
                    "no serial ports found: is the radio plugged in? (or give --port PATH)".into(),
                ));
                return Err(said);
            }
            (PickerKind::Port, items)
        }
    };
    Ok(Picker {
        kind,
        items,
        selected: 0,
    })
}

/// The armband picker over a scan's findings (label: name, MAC, signal, battery, firmware).
pub fn armbands(found: Vec<crate::myo::DeviceReport>) -> Picker {
    let items = found
        .into_iter()
        .map(|d| {
            let a = &d.advert;
            let label = format!(
                "{} {}  {}  battery {}  firmware {}",
                a.name.as_deref().unwrap_or("Myo"),
                a.mac.as_deref().unwrap_or(&a.id),
                d.rssi_text(),
                d.battery_text(),
                d.firmware_text(),
            );
            (label, PickItem::Armband(a.id.clone()))
        })
        .collect();
    Picker {
        kind: PickerKind::Armband,
        items,
        selected: 0,
    }
}

impl Picker {
    /// Apply one action: up / down move the highlight (wrapping), Back closes, Accept asks for
    /// the highlighted entry to be used. The picker stays open on Accept: the App closes it
    /// when it carries the pick out (a pick refused while a load is running leaves it open).
    pub fn update(&mut self, action: Action) -> Vec<Effect> {
        match action {
            Action::PickerUp | Action::PickerDown => {
                let n = self.items.len().max(1);
                self.selected = if action == Action::PickerUp {
                    (self.selected + n - 1) % n
                } else {
                    (self.selected + 1) % n
                };
                Vec::new()
            }
            Action::Back => vec![Effect::ClosePicker],
            // Nothing highlighted (an empty list): the picker just closes.
            Action::Accept => vec![self.pick().unwrap_or(Effect::ClosePicker)],
            _ => Vec::new(),
        }
    }

    /// What using the highlighted entry asks of the App.
    fn pick(&self) -> Option<Effect> {
        let (label, item) = self.items.get(self.selected)?.clone();
        Some(match item {
            PickItem::BundledProfile => Effect::LoadProfile { dir: None, label },
            PickItem::ProfileDir(d) => Effect::LoadProfile {
                dir: Some(d),
                label,
            },
            PickItem::BundledSession => Effect::LoadSession { file: None, label },
            PickItem::SessionFile(f) => Effect::LoadSession {
                file: Some(f),
                label,
            },
            PickItem::PracticeArmband => Effect::UsePracticeArmband,
            PickItem::Gesture(g) => Effect::GestureWas(g),
            PickItem::Armband(id) => Effect::ConnectArmband { id, label },
            PickItem::Port(port) => Effect::UsePort(port),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn picker(items: Vec<(String, PickItem)>) -> Picker {
        Picker {
            kind: PickerKind::Profile,
            items,
            selected: 0,
        }
    }

    #[test]
    fn up_and_down_wrap_and_accept_asks_for_the_highlighted_entry() {
        let mut p = picker(vec![
            ("demo (bundled)".into(), PickItem::BundledProfile),
            (
                "alice".into(),
                PickItem::ProfileDir("profiles/alice".into()),
            ),
        ]);
        assert!(p.update(Action::PickerUp).is_empty());
        assert_eq!(p.selected, 1, "up from the top wraps to the bottom");
        assert!(matches!(
            p.update(Action::Accept).as_slice(),
            [Effect::LoadProfile { dir: Some(d), label }]
                if d.as_path() == std::path::Path::new("profiles/alice") && label == "alice"
        ));
        p.update(Action::PickerDown);
        assert_eq!(p.selected, 0, "down from the bottom wraps to the top");
        assert!(matches!(
            p.update(Action::Accept).as_slice(),
            [Effect::LoadProfile { dir: None, label }] if label == "demo (bundled)"
        ));
        assert!(matches!(
            p.update(Action::Back).as_slice(),
            [Effect::ClosePicker]
        ));
    }

    #[test]
    fn an_empty_picker_closes_on_accept() {
        let mut p = picker(Vec::new());
        p.update(Action::PickerDown);
        assert_eq!(p.selected, 0);
        assert!(matches!(
            p.update(Action::Accept).as_slice(),
            [Effect::ClosePicker]
        ));
    }

    #[test]
    fn feedback_needs_an_event_and_then_lists_every_gesture() {
        let dir = Path::new("no-such-folder");
        let mut ctx = ListCtx {
            profiles_dir: dir,
            sessions_dir: dir,
            bundled_profile_toml: "",
            last_event: None,
        };
        match open(Action::FeedbackName, &ctx) {
            Err(said) => assert!(
                matches!(&said[..], [Effect::Say(m)] if m.contains("no gesture recognised yet"))
            ),
            Ok(p) => panic!("opened {p:?}"),
        }
        ctx.last_event = Some(Gesture::Open);
        let p = open(Action::FeedbackName, &ctx).expect("picker");
        assert_eq!(p.kind, PickerKind::Gesture);
        assert_eq!(p.items.len(), Gesture::ALL.len());
        // The recognised gesture is named as such.
        assert_eq!(
            p.items[Gesture::Open.index()].0,
            "open  (recognised as this)"
        );
        // An unreadable folder lists the bundled entry and the practice armband only.
        let mut p = open(Action::PickSession, &ctx).expect("picker");
        assert_eq!(
            p.items,
            vec![
                ("demo-12345 (bundled)".into(), PickItem::BundledSession),
                (listing::PRACTICE_ARMBAND.into(), PickItem::PracticeArmband)
            ]
        );
        p.update(Action::PickerUp);
        assert!(matches!(
            p.update(Action::Accept).as_slice(),
            [Effect::UsePracticeArmband]
        ));
    }

    #[test]
    fn the_session_listing_is_sorted_and_leaves_out_labels_files() {
        let dir = std::env::temp_dir().join(format!("myopilot-pickers-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        for f in ["b.jsonl", "a.jsonl", "a.labels.jsonl", "notes.txt"] {
            std::fs::write(dir.join(f), "").expect("file");
        }
        let names: Vec<String> = listing::sessions(&dir)
            .into_iter()
            .map(|(l, _)| l)
            .collect();
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(
            names,
            [
                "demo-12345 (bundled)",
                "a.jsonl",
                "b.jsonl",
                listing::PRACTICE_ARMBAND
            ]
        );
    }
}
