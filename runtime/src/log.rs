//! The one log set-up of every process (ARCHITECTURE.md, "Logs"): `tracing` events, filtered by
//! `RUST_LOG` (default `info`; e.g. `RUST_LOG=debug`, `RUST_LOG=warn,iceoryx2=error`), one line
//! each on stderr as `name: message`, the level said when it is not `info` (`name: warning: …`),
//! where `name` is the process's (`action-pool base`, `executor ptu`, `[ap-launch]`): the lines
//! read as they always did, and tests and scripts that look for them find them. iceoryx2's own
//! messages go the same way, under the target `iceoryx2` (`executor ptu: warning: iceoryx2: …`),
//! instead of iceoryx2's console logger. The launcher's children write to the launcher's stderr, so a robot's log is one stream
//! in which every line says whose it is.

use std::sync::OnceLock;

use tracing::{Event, Subscriber};
use tracing_subscriber::EnvFilter;
use tracing_subscriber::fmt::format::Writer;
use tracing_subscriber::fmt::{FmtContext, FormatEvent, FormatFields};
use tracing_subscriber::registry::LookupSpan;

/// The filter used when `RUST_LOG` is not set.
pub const DEFAULT_FILTER: &str = "info";

static NAME: OnceLock<String> = OnceLock::new();

/// Whether [`init`] was called.
pub fn initialized() -> bool {
    NAME.get().is_some()
}

/// The process's name in its lines (`?` before [`init`]).
pub fn name() -> &'static str {
    NAME.get().map_or("?", String::as_str)
}

/// One log line: `name: message` at `info`, the level said otherwise (`name: warning: …`,
/// `name: error: …`, `name: debug: …`), and `iceoryx2: ` before iceoryx2's own messages. The
/// launcher's name is `[ap-launch]`, followed by a space.
struct Line;

impl<S, N> FormatEvent<S, N> for Line
where
    S: Subscriber + for<'a> LookupSpan<'a>,
    N: for<'a> FormatFields<'a> + 'static,
{
    fn format_event(
        &self,
        ctx: &FmtContext<'_, S, N>,
        mut w: Writer<'_>,
        event: &Event<'_>,
    ) -> std::fmt::Result {
        let meta = event.metadata();
        let name = name();
        w.write_str(name)?;
        w.write_str(if name.ends_with(']') { " " } else { ": " })?;
        w.write_str(match *meta.level() {
            tracing::Level::ERROR => "error: ",
            tracing::Level::WARN => "warning: ",
            tracing::Level::INFO => "",
            tracing::Level::DEBUG => "debug: ",
            tracing::Level::TRACE => "trace: ",
        })?;
        if meta.target().starts_with("iceoryx2") {
            w.write_str("iceoryx2: ")?;
        }
        ctx.field_format().format_fields(w.by_ref(), event)?;
        writeln!(w)
    }
}

/// iceoryx2's messages, as `tracing` events of the target `iceoryx2`.
struct Iceoryx2;

impl iceoryx2_log::Log for Iceoryx2 {
    fn log(
        &self,
        level: iceoryx2_log::LogLevel,
        origin: std::fmt::Arguments,
        message: std::fmt::Arguments,
    ) {
        use iceoryx2_log::LogLevel as L;
        // The origin is often the whole builder or port, printed: in full only at debug and
        // trace, its beginning otherwise.
        match level {
            L::Trace => tracing::trace!(target: "iceoryx2", "{message} ({origin})"),
            L::Debug => tracing::debug!(target: "iceoryx2", "{message} ({origin})"),
            L::Info => tracing::info!(target: "iceoryx2", "{message} ({})", short(origin)),
            L::Warn => tracing::warn!(target: "iceoryx2", "{message} ({})", short(origin)),
            L::Error | L::Fatal => {
                tracing::error!(target: "iceoryx2", "{message} ({})", short(origin))
            }
        }
    }
}

/// The first characters of an iceoryx2 origin.
fn short(origin: std::fmt::Arguments) -> String {
    const KEEP: usize = 96;
    let text = origin.to_string();
    match text.char_indices().nth(KEEP) {
        Some((i, _)) => format!("{}…", &text[..i]),
        None => text,
    }
}

static ICEORYX2: Iceoryx2 = Iceoryx2;

/// The filter `RUST_LOG` asks for, or [`DEFAULT_FILTER`]; a value that cannot be read is said
/// once and the default used.
fn filter() -> EnvFilter {
    match std::env::var("RUST_LOG") {
        Ok(v) if !v.trim().is_empty() => EnvFilter::try_new(&v).unwrap_or_else(|e| {
            eprintln!(
                "{}: warning: RUST_LOG=`{v}` is not a filter ({e}); using `{DEFAULT_FILTER}`",
                name()
            );
            EnvFilter::new(DEFAULT_FILTER)
        }),
        _ => EnvFilter::new(DEFAULT_FILTER),
    }
}

/// Sets up the process's log as `name`; call it once, first (before iceoryx2 is touched, so its
/// messages come here too). Later calls change nothing.
pub fn init(name: &str) {
    if NAME.set(name.to_string()).is_err() {
        return;
    }
    let filter = filter();
    // iceoryx2 checks its own level before it formats anything: let through what the filter
    // may want, and the filter decides.
    let most = match filter.max_level_hint() {
        Some(l) if l >= tracing::level_filters::LevelFilter::TRACE => iceoryx2_log::LogLevel::Trace,
        Some(l) if l >= tracing::level_filters::LevelFilter::DEBUG => iceoryx2_log::LogLevel::Debug,
        Some(l) if l >= tracing::level_filters::LevelFilter::INFO => iceoryx2_log::LogLevel::Info,
        Some(l) if l >= tracing::level_filters::LevelFilter::WARN => iceoryx2_log::LogLevel::Warn,
        Some(l) if l >= tracing::level_filters::LevelFilter::ERROR => iceoryx2_log::LogLevel::Error,
        Some(_) => iceoryx2_log::LogLevel::Fatal,
        None => iceoryx2_log::LogLevel::Trace,
    };
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .event_format(Line)
        .try_init();
    iceoryx2_log::set_logger(&ICEORYX2);
    iceoryx2_log::set_log_level(most);
}
