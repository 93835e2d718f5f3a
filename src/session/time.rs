//! Wall-clock time as RFC 3339 text (the `time` crate's formatter), for session headers and
//! profiles.

use std::time::{SystemTime, UNIX_EPOCH};
use time::format_description::well_known::Rfc3339;
use time::OffsetDateTime;

/// The current UTC time as `YYYY-MM-DDTHH:MM:SSZ`, for session headers.
pub fn rfc3339_utc_now() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    rfc3339_from_unix(secs)
}

/// Formats whole seconds since the Unix epoch as RFC 3339 UTC (`…Z`, no fraction); the epoch
/// itself for an instant past year 9999, which RFC 3339 cannot write.
pub(crate) fn rfc3339_from_unix(secs: u64) -> String {
    i64::try_from(secs)
        .ok()
        .and_then(|s| OffsetDateTime::from_unix_timestamp(s).ok())
        .and_then(|t| t.format(&Rfc3339).ok())
        .unwrap_or_else(|| "1970-01-01T00:00:00Z".to_string())
}

#[cfg(test)]
mod tests {
    #[test]
    fn known_instants() {
        assert_eq!(super::rfc3339_from_unix(0), "1970-01-01T00:00:00Z");
        assert_eq!(
            super::rfc3339_from_unix(951_782_400),
            "2000-02-29T00:00:00Z"
        );
        assert_eq!(
            super::rfc3339_from_unix(1_797_120_000),
            "2026-12-13T00:00:00Z"
        );
        assert_eq!(
            super::rfc3339_from_unix(1_797_120_000 + 3600 + 2 * 60 + 3),
            "2026-12-13T01:02:03Z"
        );
    }
}
