//! Exit codes: bad input (2) against failures at run time (1).
//!
//! Every error is bad input unless it was marked as a failure at run time with
//! [`AtRunTime::at_run_time`]: writing an output, finishing a log, a replay
//! whose counts disagree. Bad input is what the user can fix by changing the
//! command: arguments, configs, paths, a damaged or foreign log.
//!
//! ```
//! use umwelt::error::{AtRunTime, exit_code};
//! let bad: anyhow::Result<()> = Err(anyhow::anyhow!("scenes.p_env: 1.5 is not in [0, 1]"));
//! assert_eq!(exit_code(&bad.unwrap_err()), 2);
//! let io: anyhow::Result<()> = Err(std::io::Error::other("disk full")).at_run_time();
//! let io = io.unwrap_err();
//! assert_eq!(exit_code(&io), 1);
//! assert_eq!(io.to_string(), "disk full");
//! ```

use std::fmt;

/// A failure at run time: the inner error, shown as it is.
#[derive(Debug)]
pub struct RunTimeFailure(anyhow::Error);

impl fmt::Display for RunTimeFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}

impl std::error::Error for RunTimeFailure {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.chain().nth(1)
    }
}

/// Marks an error as a failure at run time (exit code 1).
pub trait AtRunTime<T> {
    /// The same result, its error marked as a failure at run time.
    fn at_run_time(self) -> anyhow::Result<T>;
}

impl<T, E: Into<anyhow::Error>> AtRunTime<T> for Result<T, E> {
    fn at_run_time(self) -> anyhow::Result<T> {
        self.map_err(|e| anyhow::Error::new(RunTimeFailure(e.into())))
    }
}

/// `error` as bad input when `bad_input`, else as a failure at run time (for
/// errors that know which they are, such as the recorder's).
pub fn classified(error: impl Into<anyhow::Error>, bad_input: bool) -> anyhow::Error {
    let error = error.into();
    if bad_input {
        error
    } else {
        anyhow::Error::new(RunTimeFailure(error))
    }
}

/// A recorder's error, bad input or a failure at run time as it says.
pub fn record_error(error: umwelt_record::RecordError) -> anyhow::Error {
    let bad_input = error.is_bad_input();
    classified(error, bad_input)
}

/// The exit code of an error: 1 for a failure at run time, 2 for bad input.
pub fn exit_code(error: &anyhow::Error) -> u8 {
    if error.chain().any(|cause| cause.is::<RunTimeFailure>()) {
        1
    } else {
        2
    }
}

/// An error and its causes on one line, `outer: inner: …`, leaving out a
/// cause that its outer message already quotes (many error types print their
/// source and also return it).
pub fn one_line(error: &anyhow::Error) -> String {
    let mut text = error.to_string();
    for cause in error.chain().skip(1).map(ToString::to_string) {
        if !text.contains(&cause) {
            text = format!("{text}: {cause}");
        }
    }
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cause_that_its_message_quotes_is_given_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file or directory");
        let quoted =
            anyhow::Error::new(io).context("cannot create x.mcap: No such file or directory");
        assert_eq!(
            one_line(&quoted),
            "cannot create x.mcap: No such file or directory"
        );
        let plain = anyhow::anyhow!("disk full").context("cannot write C.npy");
        assert_eq!(one_line(&plain), "cannot write C.npy: disk full");
        assert_eq!(exit_code(&plain), 2);
        let failed: anyhow::Result<()> = Err(plain).at_run_time();
        let failed = failed.unwrap_err().context("run sim2");
        assert_eq!(one_line(&failed), "run sim2: cannot write C.npy: disk full");
        assert_eq!(exit_code(&failed), 1);
    }
}
