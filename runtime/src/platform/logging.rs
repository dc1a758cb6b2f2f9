//! Process logs: one `tracing` subscriber for every `astron` subcommand, set up once in `main`.
//!
//! - **Levels and `RUST_LOG`**: an [`EnvFilter`]; without `RUST_LOG` (or with it empty) the
//!   filter is [`DEFAULT_FILTER`]. A `RUST_LOG` that does not parse is a start-up error
//!   ([`LoggingError`]), not silently ignored.
//! - **Spans**: each process enters one span named by its role (`runtime`, `base-driver`,
//!   `sim-world`, `record`, `replay`, `bridge`, `demo`, `map`) with its robot name, so every line
//!   says which process of which stack wrote it; the threads a process starts enter the same
//!   span.
//! - **Never blocking the caller**: lines go through a bounded queue to a writer thread
//!   (`tracing_appender`'s lossy non-blocking writer). When stderr is a full pipe that nobody
//!   reads, the queue fills and further lines are dropped and counted ([`dropped_lines`])
//!   instead of blocking the SCHED_FIFO control-loop thread in `write(2)`.
//! - **journald**: under systemd with stderr connected to the journal (`JOURNAL_STREAM` names
//!   stderr's device and inode), each line starts with the sd-daemon(3) priority `<3>` error,
//!   `<4>` warning, `<6>` info, `<7>` debug and trace, and carries no timestamp (the journal
//!   has its own), no level word (the priority is the level) and no ANSI colours. Elsewhere the
//!   usual `tracing_subscriber::fmt` line: UTC timestamp, level, spans, message, fields;
//!   coloured on a terminal only.
//!
//! - **A tap for a viewer**: [`tap_log_lines`] tees every line the filter lets through into a
//!   bounded queue (the Foxglove live view's `/log`); a full queue drops the line and counts it
//!   ([`tapped_lines_dropped`]), so a stalled viewer never holds the caller either.
//!
//! User-facing command output (results on stdout, the final `astron: …` error) is not a log
//! and does not go through here.

use std::io::IsTerminal as _;
use std::os::unix::fs::MetadataExt as _;
use std::sync::OnceLock;

use std::sync::atomic::{AtomicU64, Ordering};

use tracing::field::{Field, Visit};
use tracing::{Event, Subscriber};
use tracing_appender::non_blocking::{ErrorCounter, NonBlockingBuilder, WorkerGuard};
use tracing_subscriber::fmt::format::Writer;
use tracing_subscriber::fmt::{FmtContext, FormatEvent, FormatFields};
use tracing_subscriber::layer::{Context, Layer, SubscriberExt as _};
use tracing_subscriber::registry::LookupSpan;
use tracing_subscriber::util::SubscriberInitExt as _;
use tracing_subscriber::EnvFilter;

/// The filter without `RUST_LOG`: info and above, from every crate.
pub const DEFAULT_FILTER: &str = "info";

/// Lines the writer thread may have queued before further ones are dropped: at the runtime's
/// info rate (a few lines a second) a stall of minutes; a line is a few hundred bytes, so a
/// full queue holds a few hundred KiB. A reader that keeps up never lets it fill.
pub const QUEUED_LINES: usize = 1024;

/// The writer's count of dropped lines, once [`init`] ran.
static DROPPED: OnceLock<ErrorCounter> = OnceLock::new();

/// Why logging could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum LoggingError {
    /// `RUST_LOG` is not a filter.
    #[error("RUST_LOG={value:?}: {source}")]
    Filter {
        /// The variable's value.
        value: String,
        /// What is wrong with it.
        source: tracing_subscriber::filter::ParseError,
    },
    /// `RUST_LOG` is not UTF-8.
    #[error("RUST_LOG is not UTF-8")]
    NotUnicode,
    /// A global subscriber was set already (a second `init` in one process).
    #[error("logging was set up twice")]
    AlreadySet,
}

/// Keeps the writer thread; dropping it writes out what is queued (waiting at most about a
/// second, so a stuck stderr cannot hold the exit).
#[must_use = "dropping the guard stops the log writer"]
pub struct LogGuard {
    _worker: WorkerGuard,
}

/// Where stderr goes, which decides the line format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Output {
    /// The systemd journal: sd-daemon priorities, no timestamps, no colours.
    Journal,
    /// A terminal: the usual format, coloured.
    Terminal,
    /// Anything else (a pipe, a file): the usual format, plain.
    Plain,
}

impl Output {
    /// Where stderr goes now: the journal when `JOURNAL_STREAM` (`DEVICE:INODE`, set by systemd)
    /// names stderr itself (a child whose stderr was redirected inherits the variable but not
    /// the stream).
    pub fn detect() -> Self {
        let journal = std::env::var("JOURNAL_STREAM")
            .ok()
            .and_then(|value| parse_journal_stream(&value))
            .is_some_and(|stream| stderr_identity() == Some(stream));
        if journal {
            Output::Journal
        } else if std::io::stderr().is_terminal() {
            Output::Terminal
        } else {
            Output::Plain
        }
    }
}

/// `JOURNAL_STREAM`'s `DEVICE:INODE`, both decimal (systemd.exec(5)).
fn parse_journal_stream(value: &str) -> Option<(u64, u64)> {
    let (device, inode) = value.split_once(':')?;
    Some((device.parse().ok()?, inode.parse().ok()?))
}

/// Device and inode of stderr (an `fstat` of a duplicate of fd 2).
fn stderr_identity() -> Option<(u64, u64)> {
    use std::os::fd::AsFd as _;
    let fd = std::io::stderr().as_fd().try_clone_to_owned().ok()?;
    let metadata = std::fs::File::from(fd).metadata().ok()?;
    Some((metadata.dev(), metadata.ino()))
}

/// The filter from `RUST_LOG`, [`DEFAULT_FILTER`] without it.
pub fn filter_from_env() -> Result<EnvFilter, LoggingError> {
    match std::env::var("RUST_LOG") {
        Ok(value) if !value.trim().is_empty() => parse_filter(&value),
        Ok(_) | Err(std::env::VarError::NotPresent) => parse_filter(DEFAULT_FILTER),
        Err(std::env::VarError::NotUnicode(_)) => Err(LoggingError::NotUnicode),
    }
}

/// `value` as a filter; every directive must parse.
pub fn parse_filter(value: &str) -> Result<EnvFilter, LoggingError> {
    EnvFilter::builder()
        .parse(value)
        .map_err(|source| LoggingError::Filter {
            value: value.to_owned(),
            source,
        })
}

/// Sets up the process's logging: filter from `RUST_LOG`, the format for [`Output::detect`],
/// the lossy non-blocking writer to stderr. Keep the guard until the process ends.
pub fn init() -> Result<LogGuard, LoggingError> {
    let filter = filter_from_env()?;
    let (writer, worker) = NonBlockingBuilder::default()
        .lossy(true)
        .buffered_lines_limit(QUEUED_LINES)
        .thread_name("astron-log")
        .finish(std::io::stderr());
    let _ = DROPPED.set(writer.error_counter());
    let format = tracing_subscriber::fmt::format().with_target(false);
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(writer);
    let installed = match Output::detect() {
        Output::Journal => builder
            .with_ansi(false)
            .event_format(JournalPriority(
                format.without_time().with_level(false).with_ansi(false),
            ))
            .finish()
            .with(TapLayer)
            .try_init(),
        Output::Terminal => builder
            .with_ansi(true)
            .event_format(format)
            .finish()
            .with(TapLayer)
            .try_init(),
        Output::Plain => builder
            .with_ansi(false)
            .event_format(format.with_ansi(false))
            .finish()
            .with(TapLayer)
            .try_init(),
    };
    installed.map_err(|_| LoggingError::AlreadySet)?;
    Ok(LogGuard { _worker: worker })
}

/// Log lines dropped so far because stderr did not take them in time (0 before [`init`]).
pub fn dropped_lines() -> u64 {
    DROPPED.get().map_or(0, |counter| counter.dropped_lines() as u64)
}

/// The sd-daemon(3) prefix of a level: journald stores it as the entry's priority.
pub fn journal_priority(level: tracing::Level) -> &'static str {
    match level {
        tracing::Level::ERROR => "<3>",
        tracing::Level::WARN => "<4>",
        tracing::Level::INFO => "<6>",
        // Debug and trace are both syslog's debug.
        _ => "<7>",
    }
}

/// An event format that starts each line with its [`journal_priority`].
struct JournalPriority<F>(F);

impl<S, N, F> FormatEvent<S, N> for JournalPriority<F>
where
    S: Subscriber + for<'a> LookupSpan<'a>,
    N: for<'a> FormatFields<'a> + 'static,
    F: FormatEvent<S, N>,
{
    fn format_event(
        &self,
        ctx: &FmtContext<'_, S, N>,
        mut writer: Writer<'_>,
        event: &Event<'_>,
    ) -> std::fmt::Result {
        writer.write_str(journal_priority(*event.metadata().level()))?;
        self.0.format_event(ctx, writer, event)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use std::sync::{Arc, Mutex};

    /// A writer into a shared buffer, to see the lines a format makes.
    #[derive(Clone, Default)]
    struct Captured(Arc<Mutex<Vec<u8>>>);

    impl std::io::Write for Captured {
        fn write(&mut self, bytes: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(bytes);
            Ok(bytes.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn journal_lines_carry_the_sd_daemon_priority_and_no_time_or_colour() {
        let captured = Captured::default();
        let sink = captured.clone();
        let subscriber = tracing_subscriber::fmt()
            .with_writer(move || sink.clone())
            .with_ansi(false)
            .with_max_level(tracing::Level::TRACE)
            .event_format(JournalPriority(
                tracing_subscriber::fmt::format()
                    .with_target(false)
                    .without_time()
                    .with_level(false)
                    .with_ansi(false),
            ))
            .finish();
        tracing::subscriber::with_default(subscriber, || {
            let span = tracing::info_span!("runtime", robot = %"cafe");
            let _entered = span.enter();
            tracing::error!("e");
            tracing::warn!("w");
            tracing::info!(ticks = 3u64, "i");
            tracing::debug!("d");
            tracing::trace!("t");
        });
        let text = String::from_utf8(captured.0.lock().unwrap().clone()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines,
            [
                "<3>runtime{robot=cafe}: e",
                "<4>runtime{robot=cafe}: w",
                "<6>runtime{robot=cafe}: i ticks=3",
                "<7>runtime{robot=cafe}: d",
                "<7>runtime{robot=cafe}: t",
            ]
        );
    }

    #[test]
    fn journal_stream_is_device_and_inode() {
        assert_eq!(parse_journal_stream("8:12345"), Some((8, 12345)));
        assert_eq!(parse_journal_stream("8"), None);
        assert_eq!(parse_journal_stream("a:1"), None);
        assert_eq!(parse_journal_stream(""), None);
    }

    #[test]
    fn a_bad_filter_is_an_error_naming_it() {
        assert!(parse_filter("info,runtime=debug").is_ok());
        let error = parse_filter("runtime=loud").unwrap_err();
        assert!(
            error.to_string().starts_with("RUST_LOG=\"runtime=loud\": "),
            "{error}"
        );
    }
}

/// One log line as a viewer gets it ([`tap_log_lines`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogLine {
    /// Wall-clock time it was logged, ns since the epoch.
    pub wall_ns: u64,
    /// Its level.
    pub level: tracing::Level,
    /// The process's span (`runtime`, `record`, …), or the event's target outside any span.
    pub name: String,
    /// The message, then its fields as `name=value`.
    pub message: String,
    /// Source file of the call.
    pub file: &'static str,
    /// Source line of the call.
    pub line: u32,
}

/// The viewer's queue, once one asked for it.
static TAP: OnceLock<crossbeam_channel::Sender<LogLine>> = OnceLock::new();
/// Lines the viewer's queue had no room for.
static TAP_DROPPED: AtomicU64 = AtomicU64::new(0);

/// From now on, every log line of this process the filter lets through also goes into a
/// queue of `capacity` lines, for one viewer; `None` if the process has a tap already. A full
/// queue drops the line (counted in [`tapped_lines_dropped`]).
pub fn tap_log_lines(capacity: usize) -> Option<crossbeam_channel::Receiver<LogLine>> {
    let (sender, receiver) = crossbeam_channel::bounded(capacity);
    TAP.set(sender).ok()?;
    Some(receiver)
}

/// Lines the tap dropped because its queue was full.
pub fn tapped_lines_dropped() -> u64 {
    TAP_DROPPED.load(Ordering::Relaxed)
}

/// The layer behind [`tap_log_lines`]: nothing until a tap exists.
struct TapLayer;

impl<S> Layer<S> for TapLayer
where
    S: Subscriber + for<'a> LookupSpan<'a>,
{
    fn on_event(&self, event: &Event<'_>, ctx: Context<'_, S>) {
        let Some(tap) = TAP.get() else {
            return;
        };
        let metadata = event.metadata();
        let mut text = LineText::default();
        event.record(&mut text);
        let name = ctx
            .event_scope(event)
            .and_then(|scope| scope.from_root().next())
            .map_or_else(|| metadata.target().to_string(), |span| span.name().to_string());
        let line = LogLine {
            wall_ns: super::os::wall_ns(),
            level: *metadata.level(),
            name,
            message: text.finish(),
            file: metadata.file().unwrap_or(""),
            line: metadata.line().unwrap_or(0),
        };
        if tap.try_send(line).is_err() {
            TAP_DROPPED.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// An event's message and fields as one line of text.
#[derive(Default)]
struct LineText {
    message: String,
    fields: String,
}

impl LineText {
    fn finish(mut self) -> String {
        self.message.push_str(&self.fields);
        self.message
    }
}

impl Visit for LineText {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        use std::fmt::Write as _;
        if field.name() == "message" {
            let _ = write!(self.message, "{value:?}");
        } else {
            let _ = write!(self.fields, " {}={value:?}", field.name());
        }
    }

    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.message.push_str(value);
        } else {
            use std::fmt::Write as _;
            let _ = write!(self.fields, " {}={value}", field.name());
        }
    }
}
