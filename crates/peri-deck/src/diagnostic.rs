//! One diagnostic type for syntax and semantic errors, rendered by miette as a code
//! frame with the offending text underlined.

use miette::{GraphicalReportHandler, GraphicalTheme, LabeledSpan, NamedSource, SourceSpan};

use crate::ast::Span;

/// An error in a deck: where, what, and how to fix it.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostic {
    /// The headline.
    pub message: String,
    /// The offending text.
    pub span: Span,
    /// What the underline says.
    pub label: String,
    /// How to fix it.
    pub help: Option<String>,
    /// Other places worth showing (e.g. the first of two duplicate keys).
    pub related: Vec<(Span, String)>,
    /// A warning (the deck runs), not an error.
    pub warning: bool,
}

impl Diagnostic {
    /// An error at `span`.
    pub fn new(span: Span, message: impl Into<String>, label: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            span,
            label: label.into(),
            help: None,
            related: Vec::new(),
            warning: false,
        }
    }

    /// As a warning: the deck runs, but likely not as meant.
    pub fn warning(mut self) -> Self {
        self.warning = true;
        self
    }

    /// With a help line.
    pub fn help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }

    /// With another labelled place.
    pub fn also(mut self, span: Span, label: impl Into<String>) -> Self {
        self.related.push((span, label.into()));
        self
    }

    /// Renders as text (no colour), with file name, line and column, a code frame and
    /// the help line.
    pub fn render(&self, file: &str, source: &str) -> String {
        // Keep spans inside the text (an error at the very end points at its last character).
        let clamp = |s: Span| {
            let end = s.end.min(source.len());
            let mut start = s.start.min(end.saturating_sub(1));
            while start > 0 && !source.is_char_boundary(start) {
                start -= 1;
            }
            let mut end = end.max(start);
            while end < source.len() && !source.is_char_boundary(end) {
                end += 1;
            }
            Span { start, end }
        };
        let clamped = Diagnostic {
            span: clamp(self.span),
            related: self
                .related
                .iter()
                .map(|(s, l)| (clamp(*s), l.clone()))
                .collect(),
            ..self.clone()
        };
        let report = Report {
            diag: &clamped,
            source: NamedSource::new(file, source.to_owned()),
        };
        let mut out = String::new();
        // Messages are never wrapped: a path or a phrase stays whole on its line, so a log
        // can be searched and the text does not depend on how long the paths in it are.
        GraphicalReportHandler::new_themed(GraphicalTheme::unicode_nocolor())
            .with_width(100)
            .with_wrap_lines(false)
            .render_report(&mut out, &report)
            .expect("rendering into a String cannot fail");
        out
    }
}

/// Renders several diagnostics one after the other.
pub fn render_all(diags: &[Diagnostic], file: &str, source: &str) -> String {
    diags
        .iter()
        .map(|d| d.render(file, source))
        .collect::<Vec<_>>()
        .join("\n")
}

fn source_span(s: Span) -> SourceSpan {
    (s.start, s.end.saturating_sub(s.start)).into()
}

#[derive(Debug)]
struct Report<'a> {
    diag: &'a Diagnostic,
    source: NamedSource<String>,
}

impl std::fmt::Display for Report<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.diag.message)
    }
}

impl std::error::Error for Report<'_> {}

impl miette::Diagnostic for Report<'_> {
    fn severity(&self) -> Option<miette::Severity> {
        Some(if self.diag.warning {
            miette::Severity::Warning
        } else {
            miette::Severity::Error
        })
    }

    fn source_code(&self) -> Option<&dyn miette::SourceCode> {
        Some(&self.source)
    }

    fn help<'a>(&'a self) -> Option<Box<dyn std::fmt::Display + 'a>> {
        self.diag
            .help
            .as_ref()
            .map(|h| Box::new(h) as Box<dyn std::fmt::Display>)
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
        let main = LabeledSpan::new_primary_with_span(
            Some(self.diag.label.clone()),
            source_span(self.diag.span),
        );
        let rest = self
            .diag
            .related
            .iter()
            .map(|(s, l)| LabeledSpan::new_with_span(Some(l.clone()), source_span(*s)));
        Some(Box::new(std::iter::once(main).chain(rest)))
    }
}
