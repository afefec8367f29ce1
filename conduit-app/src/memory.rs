//! Memory a run needs, checked before anything is allocated: a grid too large for the machine is
//! refused with the figure instead of aborting the process when the allocation fails.

use anyhow::{Result, bail};

/// Share of the available memory a run may plan to use (the rest is left to the system and to
/// the buffers the estimate does not count).
pub const USABLE_SHARE: f64 = 0.9;

/// Bytes of memory available to a new allocation (`MemAvailable` in /proc/meminfo), or None
/// where the system does not say.
pub fn available_bytes() -> Option<u128> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    parse_meminfo(&text)
}

fn parse_meminfo(text: &str) -> Option<u128> {
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u128 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Human-readable size.
pub fn format_bytes(bytes: u128) -> String {
    let b = bytes as f64;
    if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.1} kB", b / 1e3)
    }
}

/// Refuses `needed` bytes (for what `key` sets) when they exceed the usable share of the
/// available memory; where the available memory is unknown, only sizes no machine has (above
/// 2^48 bytes) are refused.
pub fn ensure_fits(key: &str, needed: u128) -> Result<()> {
    let (limit, available) = match available_bytes() {
        Some(a) => ((a as f64 * USABLE_SHARE) as u128, format_bytes(a)),
        None => (1u128 << 48, "an unknown amount".to_string()),
    };
    if needed > limit {
        bail!(
            "{key}: this needs about {} of memory, but {available} is available (at most {:.0}% of it is used); lower {key}",
            format_bytes(needed),
            USABLE_SHARE * 100.0
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn meminfo_gives_the_available_bytes() {
        let text = "MemTotal:       24000000 kB\nMemFree:  100 kB\nMemAvailable:   2000 kB\n";
        assert_eq!(parse_meminfo(text), Some(2000 * 1024));
        assert_eq!(parse_meminfo("MemTotal: 1 kB\n"), None);
    }

    #[test]
    fn a_size_beyond_the_machine_is_refused_with_the_figure() {
        let e = ensure_fits("--n", 1u128 << 60).unwrap_err().to_string();
        assert!(e.contains("--n") && e.contains("GB"), "{e}");
        ensure_fits("--n", 1 << 20).unwrap();
    }
}
