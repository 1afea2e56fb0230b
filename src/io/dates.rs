//! Time stamps of instrument files as civil dates.

/// Seconds from Igor's epoch, 1904-01-01 00:00 (the classic Macintosh one),
/// to the Unix epoch, 1970-01-01 00:00: 24107 days.
pub(super) const MAC_TO_UNIX: i64 = 24_107 * 86_400;

/// `YYYY-MM-DD HH:MM:SS` (UTC, proleptic Gregorian calendar) of `seconds`
/// since 1970-01-01 00:00 UTC.
pub(super) fn civil(seconds: i64) -> String {
    let (days, rest) = (seconds.div_euclid(86_400), seconds.rem_euclid(86_400));
    // Days to a civil date (Howard Hinnant's algorithm, eras of 400 years).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02} {:02}:{:02}:{:02}", rest / 3600, rest / 60 % 60, rest % 60)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_dates() {
        assert_eq!(civil(0), "1970-01-01 00:00:00");
        assert_eq!(civil(-1), "1969-12-31 23:59:59");
        assert_eq!(civil(951_782_400), "2000-02-29 00:00:00");
        assert_eq!(civil(951_868_799), "2000-02-29 23:59:59");
        assert_eq!(civil(951_868_800), "2000-03-01 00:00:00");
        // 1900 was no leap year, 2000 was.
        assert_eq!(civil(-2_203_891_200), "1900-03-01 00:00:00");
        assert_eq!(civil(1_311_439_776), "2011-07-23 16:49:36");
        assert_eq!(civil(i64::from(u32::MAX)), "2106-02-07 06:28:15");
        // Igor's and the classic Macintosh's epoch.
        assert_eq!(civil(-MAC_TO_UNIX), "1904-01-01 00:00:00");
        assert_eq!(civil(3_000_000_000 - MAC_TO_UNIX), "1999-01-24 05:20:00");
        assert_eq!(civil(3_786_912_000 - MAC_TO_UNIX), "2024-01-01 00:00:00");
    }
}
