//! Logging: tracing-subscriber with an env-filter, pretty or JSON lines.

use tracing_subscriber::EnvFilter;

use crate::config::LogFormat;

/// Installs the global subscriber once (later calls are ignored). Noisy transport crates are
/// held at `warn` unless the filter names them.
pub fn init(filter: &str, format: LogFormat) {
    let filter = EnvFilter::try_new(format!("{filter},h2=warn,hyper=warn,tower=warn"))
        .unwrap_or_else(|_| EnvFilter::new("info"));
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_target(false);
    let _ = match format {
        LogFormat::Json => builder.json().try_init(),
        LogFormat::Pretty => builder.try_init(),
    };
}
