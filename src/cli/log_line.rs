//! `epec serve`'s text log line: the layout of `tracing_subscriber`'s full format without
//! colours (`2026-12-24T00:17:07.949228Z  INFO request{request_id=… method=GET
//! route=/healthz}: epec::api::middleware: request status=200 …`), written with a handful
//! of plain string writes.
//!
//! The full format paints every part through `nu_ansi_term` and formats the time from
//! scratch for every line, even with colours off: about 6,000 instructions of the 30,000
//! that the request layer cost per `/healthz` (callgrind, `examples/bare_serve` with one
//! layer against none). Here the date and time of the current second are formatted once a
//! second per thread, and the rest is copied. [`PlainFields`] writes the fields as the
//! default field formatter does without colours (messages and errors escaped the same
//! way), without going through its colour styles either. A test compares both with the
//! full format, line for line.

use std::cell::RefCell;
use std::fmt::{self, Write as _};

use tracing::field::{Field, Visit};
use tracing::{Event, Level, Subscriber};
use tracing_log::NormalizeEvent;
use tracing_subscriber::field::RecordFields;
use tracing_subscriber::fmt::format::Writer;
use tracing_subscriber::fmt::{FmtContext, FormatEvent, FormatFields, FormattedFields};
use tracing_subscriber::registry::LookupSpan;

/// The event formatter (for text lines without colours).
#[derive(Debug, Clone, Copy, Default)]
pub struct PlainLine;

thread_local! {
    /// The last second formatted on this thread, and its `YYYY-MM-DDTHH:MM:SS`.
    static SECOND: RefCell<(u64, String)> = const { RefCell::new((u64::MAX, String::new())) };
}

/// `YYYY-MM-DDTHH:MM:SS.ffffffZ` of now (UTC, microseconds), as the full format writes it.
fn write_now(w: &mut impl fmt::Write) -> fmt::Result {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    SECOND.with(|s| write_time(w, now.as_secs(), now.subsec_micros(), &mut s.borrow_mut()))
}

/// `secs` (since the Unix epoch) and `micros` as `YYYY-MM-DDTHH:MM:SS.ffffffZ`, with
/// `second` holding the last second formatted and its text.
fn write_time(
    w: &mut impl fmt::Write,
    secs: u64,
    micros: u32,
    second: &mut (u64, String),
) -> fmt::Result {
    if second.0 != secs {
        let whole = std::time::UNIX_EPOCH + std::time::Duration::from_secs(secs);
        let text = humantime::format_rfc3339_seconds(whole).to_string();
        // `…:SS` without the `Z`.
        second.1 = text.trim_end_matches('Z').to_string();
        second.0 = secs;
    }
    w.write_str(&second.1)?;
    let mut digits = [b'0'; 6];
    let mut n = micros.min(999_999);
    for d in digits.iter_mut().rev() {
        *d = b'0' + (n % 10) as u8;
        n /= 10;
    }
    w.write_char('.')?;
    // Six ASCII digits.
    w.write_str(std::str::from_utf8(&digits).map_err(|_| fmt::Error)?)?;
    w.write_char('Z')
}

fn level(l: Level) -> &'static str {
    match l {
        Level::TRACE => "TRACE",
        Level::DEBUG => "DEBUG",
        Level::INFO => " INFO",
        Level::WARN => " WARN",
        Level::ERROR => "ERROR",
    }
}

impl<S, N> FormatEvent<S, N> for PlainLine
where
    S: Subscriber + for<'a> LookupSpan<'a>,
    N: for<'a> FormatFields<'a> + 'static,
{
    fn format_event(
        &self,
        ctx: &FmtContext<'_, S, N>,
        mut w: Writer<'_>,
        event: &Event<'_>,
    ) -> fmt::Result {
        // Records of the `log` crate carry their own target and level.
        let normalized = event.normalized_metadata();
        let meta = normalized.as_ref().unwrap_or_else(|| event.metadata());
        write_now(&mut w)?;
        w.write_char(' ')?;
        w.write_str(level(*meta.level()))?;
        w.write_char(' ')?;
        if let Some(scope) = ctx.event_scope() {
            let mut seen = false;
            for span in scope.from_root() {
                w.write_str(span.metadata().name())?;
                seen = true;
                let ext = span.extensions();
                if let Some(fields) = ext.get::<FormattedFields<N>>()
                    && !fields.is_empty()
                {
                    w.write_char('{')?;
                    w.write_str(&fields.fields)?;
                    w.write_char('}')?;
                }
                w.write_char(':')?;
            }
            if seen {
                w.write_char(' ')?;
            }
        }
        w.write_str(meta.target())?;
        w.write_str(": ")?;
        ctx.format_fields(w.by_ref(), event)?;
        w.write_char('\n')
    }
}

/// The field formatter (for text lines without colours).
#[derive(Debug, Clone, Copy, Default)]
pub struct PlainFields;

impl<'w> FormatFields<'w> for PlainFields {
    fn format_fields<R: RecordFields>(&self, writer: Writer<'w>, fields: R) -> fmt::Result {
        let mut v = FieldWriter {
            w: writer,
            first: true,
            result: Ok(()),
        };
        fields.record(&mut v);
        v.result
    }
}

struct FieldWriter<'w> {
    w: Writer<'w>,
    first: bool,
    result: fmt::Result,
}

/// Control characters a terminal could act on, written out as escapes (as the default
/// formatter does for messages and errors).
struct Escaped<T>(T);

struct EscapingWriter<'a, 'b>(&'a mut fmt::Formatter<'b>);

impl fmt::Write for EscapingWriter<'_, '_> {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        if !s.chars().any(|c| {
            matches!(
                c,
                '\x1b' | '\x07' | '\x08' | '\x0c' | '\x7f' | '\u{80}'..='\u{9f}'
            )
        }) {
            return self.0.write_str(s);
        }
        for c in s.chars() {
            match c {
                '\x1b' => self.0.write_str("\\x1b")?,
                '\x07' => self.0.write_str("\\x07")?,
                '\x08' => self.0.write_str("\\x08")?,
                '\x0c' => self.0.write_str("\\x0c")?,
                '\x7f' => self.0.write_str("\\x7f")?,
                '\u{80}'..='\u{9f}' => write!(self.0, "\\u{{{:x}}}", c as u32)?,
                c => fmt::Write::write_char(self.0, c)?,
            }
        }
        Ok(())
    }
}

impl<T: fmt::Debug> fmt::Debug for Escaped<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(EscapingWriter(f), "{:?}", self.0)
    }
}

impl<T: fmt::Display> fmt::Display for Escaped<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(EscapingWriter(f), "{}", self.0)
    }
}

/// An error's chain of sources, `[first, second]`.
struct Sources<'a>(&'a (dyn std::error::Error + 'static));

impl fmt::Display for Sources<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut list = f.debug_list();
        let mut next = Some(self.0);
        while let Some(e) = next {
            list.entry(&Escaped(format_args!("{e}")));
            next = e.source();
        }
        list.finish()
    }
}

impl Visit for FieldWriter<'_> {
    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.record_debug(field, &format_args!("{value}"));
        } else {
            self.record_debug(field, &value);
        }
    }

    fn record_error(&mut self, field: &Field, value: &(dyn std::error::Error + 'static)) {
        match value.source() {
            Some(source) => self.record_debug(
                field,
                &format_args!(
                    "{} {}.sources={}",
                    Escaped(format_args!("{value}")),
                    field.name(),
                    Sources(source)
                ),
            ),
            None => self.record_debug(field, &format_args!("{}", Escaped(format_args!("{value}")))),
        }
    }

    fn record_debug(&mut self, field: &Field, value: &dyn fmt::Debug) {
        if self.result.is_err() {
            return;
        }
        let name = field.name();
        // The `log` crate's metadata, already in the line's level and target.
        if name.starts_with("log.") {
            return;
        }
        if self.first {
            self.first = false;
        } else if let Err(e) = self.w.write_char(' ') {
            self.result = Err(e);
            return;
        }
        self.result = if name == "message" {
            write!(self.w, "{:?}", Escaped(value))
        } else {
            let name = name.strip_prefix("r#").unwrap_or(name);
            self.w
                .write_str(name)
                .and_then(|()| self.w.write_char('='))
                .and_then(|()| write!(self.w, "{value:?}"))
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};
    use tracing_subscriber::fmt::MakeWriter;

    #[derive(Clone, Default)]
    struct Buf(Arc<Mutex<Vec<u8>>>);

    impl std::io::Write for Buf {
        fn write(&mut self, d: &[u8]) -> std::io::Result<usize> {
            self.0.lock().expect("buf").extend_from_slice(d);
            Ok(d.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    impl<'a> MakeWriter<'a> for Buf {
        type Writer = Buf;
        fn make_writer(&'a self) -> Buf {
            self.clone()
        }
    }

    /// An error with a source that has a control character in it.
    #[derive(Debug)]
    struct Chain;

    impl fmt::Display for Chain {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("outer \u{7} bell")
        }
    }

    impl std::error::Error for Chain {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            Some(&Inner)
        }
    }

    #[derive(Debug)]
    struct Inner;

    impl fmt::Display for Inner {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("inner \u{1b}[1m cause")
        }
    }

    impl std::error::Error for Inner {}

    /// The same events through the full format without colours and through this one.
    fn both(events: impl Fn()) -> (String, String) {
        let full = Buf::default();
        let plain = Buf::default();
        let sub = tracing_subscriber::fmt()
            .with_ansi(false)
            .with_writer(full.clone())
            .with_max_level(Level::TRACE)
            .finish();
        tracing::subscriber::with_default(sub, &events);
        let sub = tracing_subscriber::fmt()
            .with_ansi(false)
            .event_format(PlainLine)
            .fmt_fields(PlainFields)
            .with_writer(plain.clone())
            .with_max_level(Level::TRACE)
            .finish();
        tracing::subscriber::with_default(sub, &events);
        let text = |b: Buf| String::from_utf8(b.0.lock().expect("buf").clone()).expect("utf-8");
        (text(full), text(plain))
    }

    /// A line without its timestamp (the part before the first space).
    fn untimed(line: &str) -> &str {
        line.split_once(' ').map_or(line, |(_, rest)| rest)
    }

    #[test]
    fn lines_read_as_the_full_format_writes_them() {
        let (full, plain) = both(|| {
            let span = tracing::info_span!("request", request_id = %"ab-1", method = %"GET");
            let _in = span.enter();
            tracing::info!(status = 200u16, path = %"/healthz", latency_ms = 0.125, "request");
            let inner = tracing::warn_span!("inner", n = 3);
            let _i = inner.enter();
            tracing::error!(error = %"disk \u{1b}[31m full", quoted = "a \"b\"", "failed: {}", 7);
            tracing::debug!("plain \u{1b}[2J \u{85} end");
            tracing::trace!(flag = true, r#type = "kind", n = -3i64, x = f64::NAN);
            let io = std::io::Error::other(Chain);
            let e: &(dyn std::error::Error + 'static) = &io;
            tracing::warn!(error = e, "with sources");
            let plain_error: &(dyn std::error::Error + 'static) = &Chain;
            tracing::warn!(error = plain_error);
            tracing::info!(message = "as a field", other = 1u64);
        });
        let (full, plain): (Vec<&str>, Vec<&str>) =
            (full.lines().collect(), plain.lines().collect());
        assert_eq!(full.len(), 7, "{full:?}");
        assert_eq!(plain.len(), 7, "{plain:?}");
        for (f, p) in full.iter().zip(&plain) {
            assert_eq!(untimed(f), untimed(p));
        }
        // The line the service writes for every request.
        assert_eq!(
            untimed(plain[0]),
            " INFO request{request_id=ab-1 method=GET}: epec::cli::log_line::tests: request status=200 path=/healthz latency_ms=0.125"
        );
    }

    #[test]
    fn the_timestamp_is_rfc_3339_with_microseconds_in_utc() {
        // Dates worked out by hand from the seconds since 1970: 1,798,071,427 s is
        // 20,811 days (2026-12-24) and 1,027 s (00:17:07).
        let mut cache = (u64::MAX, String::new());
        let mut at = |secs, micros| {
            let mut s = String::new();
            write_time(&mut s, secs, micros, &mut cache).expect("time");
            s
        };
        assert_eq!(at(0, 0), "1970-01-01T00:00:00.000000Z");
        assert_eq!(at(1_798_071_427, 949_228), "2026-12-24T00:17:07.949228Z");
        assert_eq!(at(1_798_071_427, 5), "2026-12-24T00:17:07.000005Z");
        // The cached second is replaced when the second changes, across a day too.
        assert_eq!(at(1_798_071_428, 0), "2026-12-24T00:17:08.000000Z");
        assert_eq!(
            at(1_798_071_427 + 86_400 - 1_028, 999_999),
            "2026-12-24T23:59:59.999999Z"
        );
        assert_eq!(
            at(1_798_071_427 + 86_400 - 1_027, 1),
            "2026-12-25T00:00:00.000001Z"
        );
        // Now: parses back to within a microsecond of the clock.
        let before = std::time::SystemTime::now();
        let mut s = String::new();
        write_now(&mut s).expect("time");
        let after = std::time::SystemTime::now();
        let parsed = humantime::parse_rfc3339(&s).expect("RFC 3339");
        let slack = std::time::Duration::from_micros(1);
        assert!(parsed + slack >= before && parsed <= after, "{s}");
    }
}
