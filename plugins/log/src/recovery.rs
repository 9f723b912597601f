//! What a log that broke off (a killed run, a full disk) still holds.

/// The latest log time \[s\] a streaming reader reaches in `bytes` before the file breaks off
/// (0 for a file with no message); `None` without an MCAP header.
pub fn readable_until_s(bytes: &[u8]) -> Option<f64> {
    let mut latest_ns = 0;
    for message in mcap::MessageStream::new(bytes).ok()? {
        match message {
            Ok(m) => latest_ns = latest_ns.max(m.log_time),
            Err(_) => break,
        }
    }
    Some(latest_ns as f64 * 1e-9)
}
