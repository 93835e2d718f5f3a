//! The help overlay as a component: whether it is open, how actions open and close it, and
//! its drawing (every binding of the screen's keymap table and the global one, with what each
//! action does).

use super::action::Action;
use super::effect::Effect;
use super::keymap::{Keymap, Scope};
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Block, Clear, Paragraph};
use ratatui::Frame;

/// The help overlay's state.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Help {
    /// The overlay is open (its keymap table is in force).
    pub open: bool,
}

impl Help {
    /// Apply one action: Help opens or closes it, Back closes it. It asks nothing of the App.
    pub fn update(&mut self, action: Action) -> Vec<Effect> {
        match action {
            Action::Help => self.open = !self.open,
            Action::Back => self.open = false,
            _ => {}
        }
        Vec::new()
    }

    /// Close it (another screen or a picker takes over).
    pub fn close(&mut self) {
        self.open = false;
    }
}

/// Draw the help overlay centred on `body`: the bindings of `screen` (the screen's keymap
/// table) and the global ones, in two columns when one would not hold them and the terminal
/// is wide enough.
pub(crate) fn view(keymap: &Keymap, screen: Scope, frame: &mut Frame, body: Rect) {
    let mut lines = Vec::new();
    for scope in [screen, Scope::Global] {
        lines.push(Line::styled(
            format!("[{}]", scope.table()),
            Style::new().add_modifier(Modifier::BOLD),
        ));
        for (k, a) in keymap.bindings(scope) {
            lines.push(Line::from(format!(
                "  {:<10} {}",
                k.to_string(),
                a.describe()
            )));
        }
    }
    lines.push(Line::from(""));
    lines.push(Line::from(
        "Bindings come from keymaps/default.toml plus your --keymap file.",
    ));
    // Two columns when one would not hold every binding and the terminal is wide enough.
    let rows = lines.len() as u16;
    let two = rows + 2 > body.height.min(30) && body.width >= 100;
    let (w, h) = if two {
        (body.width.min(140), body.height.min(rows.div_ceil(2) + 2))
    } else {
        (body.width.min(70), body.height.min(30))
    };
    let area = Rect::new(
        body.x + (body.width - w) / 2,
        body.y + (body.height - h) / 2,
        w,
        h,
    );
    frame.render_widget(Clear, area);
    let block = Block::bordered().title(" help ");
    let inner = block.inner(area);
    frame.render_widget(block, area);
    if two {
        let [a, b] = Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)])
            .areas(inner);
        let second = lines.split_off(lines.len().div_ceil(2));
        frame.render_widget(Paragraph::new(lines), a);
        frame.render_widget(Paragraph::new(second), b);
    } else {
        frame.render_widget(Paragraph::new(lines), inner);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn help_toggles_and_back_closes() {
        let mut h = Help::default();
        assert!(h.update(Action::Help).is_empty());
        assert!(h.open);
        h.update(Action::Help);
        assert!(!h.open);
        h.update(Action::Help);
        h.update(Action::Back);
        assert!(!h.open);
        h.update(Action::PlayPause);
        assert!(!h.open, "other actions leave it as it is");
    }
}
