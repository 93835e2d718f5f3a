//! The one list of the platform kinds there are. Everything that names or picks a platform reads
//! it: the command line's `--platform` values (with their help), the scripts' `platform`
//! directive, the console's platform key (the turn follows the list's order) and its words,
//! the flight loop's builder. Adding a platform is its folder and one line in [`SHIPPED`].

use super::link::LinkConfig;
use super::{Platform, PlatformSettings};

/// A platform kind: its name, what it is, what it needs, and how it is built.
pub struct PlatformEntry {
    /// Its name on the command line, in scripts, on screen and in recordings ("heli-sim").
    pub name: &'static str,
    /// What it is, in a few words ("the built-in simulated helicopter").
    pub about: &'static str,
    /// A real machine: the console starts on it disarmed, and its switch words lead with so.
    pub real: bool,
    /// It needs the radio link (`--port`, or the console's port picker): it joins the
    /// platform key's turn only once a port is known, and scripted runs cannot use it.
    pub radio: bool,
    /// What arming lets the operator do with it ("fly", "move the arm").
    pub verb: &'static str,
    /// A new one, at rest and holding, with the profile's settings and `link` (the radio's);
    /// an error naming what is missing (a radio platform without a link).
    pub build: BuildPlatform,
}

/// How a [`PlatformEntry`] builds its platform: from the profile's settings and the radio's
/// (None: no port given); an error says what is missing.
pub type BuildPlatform =
    fn(&PlatformSettings, Option<&LinkConfig>) -> Result<Box<dyn Platform>, String>;

/// Which platform it is: its entry in the registry.
pub type PlatformKind = &'static PlatformEntry;

impl PartialEq for PlatformEntry {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name
    }
}

impl Eq for PlatformEntry {}

impl std::fmt::Debug for PlatformEntry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name)
    }
}

impl PlatformEntry {
    /// A new platform of this kind (see [`PlatformEntry::build`]).
    pub fn start(
        &'static self,
        settings: &PlatformSettings,
        link: Option<&LinkConfig>,
    ) -> Result<Box<dyn Platform>, String> {
        (self.build)(settings, link)
    }

    /// The error of a radio platform started without a link.
    pub fn needs_port(&self) -> String {
        format!("{} needs --port PATH on the command line", self.name)
    }
}

/// An ordered list of platform kinds: [`SHIPPED`] in the program; tests add their own.
#[derive(Debug, Clone, Copy)]
pub struct Registry {
    entries: &'static [PlatformKind],
}

impl Registry {
    /// A registry of `entries`, in the platform key's order; the first is the default (an
    /// empty list does not compile as a `static`: the const assertion fails).
    pub const fn new(entries: &'static [PlatformKind]) -> Registry {
        assert!(!entries.is_empty(), "a registry needs a platform kind");
        Registry { entries }
    }

    /// The kinds, in order.
    pub fn entries(&self) -> &'static [PlatformKind] {
        self.entries
    }

    /// The kind called `name`.
    pub fn find(&self, name: &str) -> Option<PlatformKind> {
        self.entries.iter().copied().find(|e| e.name == name)
    }

    /// The kind the console starts on when none is named: the first.
    pub fn default_kind(&self) -> PlatformKind {
        self.entries[0]
    }

    /// The kind after `kind` in the platform key's turn: the next in order whose needs are met
    /// (`radio_known`: a radio port is known), round to the first.
    pub fn next_after(&self, kind: PlatformKind, radio_known: bool) -> PlatformKind {
        let at = self.entries.iter().position(|e| *e == kind).unwrap_or(0);
        (1..=self.entries.len())
            .map(|i| self.entries[(at + i) % self.entries.len()])
            .find(|e| radio_known || !e.radio)
            .unwrap_or(kind)
    }

    /// The kind a radio port picked in the console flies: `current` when it uses a radio,
    /// else the first that does (None: no kind uses one).
    pub fn radio_kind(&self, current: PlatformKind) -> Option<PlatformKind> {
        if current.radio {
            return Some(current);
        }
        self.entries.iter().copied().find(|e| e.radio)
    }

    /// The names of the kinds that satisfy `keep`, as a message lists them ("heli-sim |
    /// ur5-sim").
    pub fn names(&self, keep: impl Fn(&PlatformEntry) -> bool) -> String {
        let names: Vec<&str> = self
            .entries
            .iter()
            .filter(|e| keep(e))
            .map(|e| e.name)
            .collect();
        names.join(" | ")
    }
}

/// The platforms myopilot ships, in the platform key's order (heli-sim first: the default).
pub static SHIPPED: Registry = Registry::new(&[
    &super::heli::station::HELI_SIM,
    &super::heli::station::HELI_XBEE,
    &super::ur5::station::UR5_SIM,
]);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_turn_skips_the_radio_until_a_port_is_known() {
        let r = SHIPPED;
        let sim = r.find("heli-sim").expect("heli-sim");
        let xbee = r.find("heli-xbee").expect("heli-xbee");
        let ur5 = r.find("ur5-sim").expect("ur5-sim");
        assert_eq!(r.default_kind(), sim);
        assert_eq!(r.next_after(sim, false), ur5);
        assert_eq!(r.next_after(ur5, false), sim);
        assert_eq!(r.next_after(sim, true), xbee);
        assert_eq!(r.next_after(xbee, true), ur5);
        assert_eq!(r.radio_kind(sim), Some(xbee));
        assert_eq!(r.names(|e| !e.radio), "heli-sim | ur5-sim");
        assert!(r.find("heli").is_none());
    }

    #[test]
    fn names_are_unique() {
        let names: std::collections::BTreeSet<_> =
            SHIPPED.entries().iter().map(|e| e.name).collect();
        assert_eq!(names.len(), SHIPPED.entries().len());
    }

    #[test]
    fn a_radio_platform_needs_a_link() {
        let xbee = SHIPPED.find("heli-xbee").expect("heli-xbee");
        let err = xbee.start(&PlatformSettings::default(), None).err();
        assert_eq!(
            err.as_deref(),
            Some("heli-xbee needs --port PATH on the command line")
        );
    }
}
