//! The help overlay as a component: whether it is open, how actions open and close it, and
//! its drawing (every binding of the screen's keymap table and the global one, with what each
//! action does), scrolled a line or a page at a time where the terminal cannot hold it.

use super::action::Action;
use super::effect::Effect;
use super::keymap::{Keymap, Scope};
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::Line;
use ratatui::text::Span;
use ratatui::widgets::{Block, Clear, Paragraph};
use ratatui::Frame;
use std::cell::Cell;

/// The help overlay's state.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Help {
    /// The overlay is open (its keymap table is in force).
    pub open: bool,
    /// Lines scrolled off the top.
    pub scroll: u16,
    /// The last drawing's furthest scroll and page height, lines: scrolling stops there, so a
    /// key never moves past the end unseen. Set by [`view`] (the size is only known there).
    fit: Cell<(u16, u16)>,
}

impl Help {
    /// Apply one action: Help opens (at the top) or closes it, Back closes it, the scroll
    /// actions move it a line or a page. It asks nothing of the App.
    pub fn update(&mut self, action: Action) -> Vec<Effect> {
        let (max, page) = self.fit.get();
        let page = page.max(1);
        match action {
            Action::Help => {
                self.open = !self.open;
                self.scroll = 0;
            }
            Action::Back => self.open = false,
            Action::ScrollUp => self.scroll = self.scroll.saturating_sub(1),
            Action::ScrollDown => self.scroll = (self.scroll + 1).min(max),
            Action::PageUp => self.scroll = self.scroll.saturating_sub(page),
            Action::PageDown => self.scroll = self.scroll.saturating_add(page).min(max),
            _ => {}
        }
        Vec::new()
    }

    /// Close it (another screen or a picker takes over).
    pub fn close(&mut self) {
        self.open = false;
    }
}

/// Draw the help overlay centred on `body`: `gestures` (a heading, then what each gesture
/// commands on the platform in use), the bindings of `screen` (the screen's keymap table) and
/// the global ones, in two columns when one would not hold them and the terminal
/// is wide enough, else one column scrolled by `help.scroll` with "more ↑" / "more ↓" on its
/// border where lines are out of sight.
pub(crate) fn view(
    help: &Help,
    keymap: &Keymap,
    screen: Scope,
    gestures: &[String],
    frame: &mut Frame,
    body: Rect,
) {
    let mut lines = Vec::new();
    // What each gesture does on the platform in use, first: the operator's own commands.
    for (i, g) in gestures.iter().enumerate() {
        lines.push(if i == 0 {
            Line::styled(g.clone(), Style::new().add_modifier(Modifier::BOLD))
        } else {
            Line::from(g.clone())
        });
    }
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
        "Keys from keymaps/default.toml (a --keymap FILE is laid over it).",
    ));
    // Two columns when one would not hold every binding and each column holds the widest
    // line whole; otherwise one column that scrolls (a cut description reads as another key).
    let rows = lines.len() as u16;
    let widest = lines.iter().map(Line::width).max().unwrap_or(0) as u16;
    let two = rows + 2 > body.height.min(30) && (body.width.min(140) - 2) / 2 > widest;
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
    let mut block = Block::bordered().title(" help ");
    let page = h.saturating_sub(2);
    let max = if two { 0 } else { rows.saturating_sub(page) };
    help.fit.set((max, page));
    let scroll = help.scroll.min(max);
    if max > 0 {
        let mark = Style::new().add_modifier(Modifier::BOLD);
        if scroll > 0 {
            block = block.title_top(Line::from(Span::styled(" more ↑ ", mark)).right_aligned());
        }
        if scroll < max {
            block = block.title_bottom(Line::from(Span::styled(" more ↓ ", mark)).right_aligned());
        }
        block = block.title_bottom(Line::from(" ↑↓ PgUp PgDn scroll "));
    }
    let inner = block.inner(area);
    frame.render_widget(block, area);
    if two {
        let [a, b] = Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)])
            .areas(inner);
        let second = lines.split_off(lines.len().div_ceil(2));
        frame.render_widget(Paragraph::new(lines), a);
        frame.render_widget(Paragraph::new(second), b);
    } else {
        frame.render_widget(Paragraph::new(lines).scroll((scroll, 0)), inner);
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

    #[test]
    fn scrolling_stops_at_the_end_the_last_drawing_found_and_opening_starts_at_the_top() {
        let mut h = Help::default();
        h.update(Action::Help);
        h.fit.set((5, 3));
        h.update(Action::ScrollDown);
        assert_eq!(h.scroll, 1);
        h.update(Action::PageDown);
        assert_eq!(h.scroll, 4);
        h.update(Action::PageDown);
        assert_eq!(h.scroll, 5, "no further than the last line");
        h.update(Action::PageUp);
        assert_eq!(h.scroll, 2);
        h.update(Action::PageUp);
        h.update(Action::ScrollUp);
        assert_eq!(h.scroll, 0);
        h.update(Action::PageDown);
        h.update(Action::Help);
        h.update(Action::Help);
        assert_eq!(h.scroll, 0, "reopened at the top");
    }
}
