//! The documented exit codes, and why a command failed: an error of the study crate (which
//! knows its exit class, [`ridesweep_study::Error::exit_class`]) or a usage error of the
//! command line itself. No downcasting: the type says the class.

/// The documented exit codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    Ok = 0,
    Failed = 1,
    Usage = 2,
    Conflict = 3,
    Io = 4,
    Interrupted = 130,
    Terminated = 143,
}

/// Why a command failed.
#[derive(Debug)]
pub enum Failure {
    /// An error of the study crate, of the class it says (boxed: some carry whole paths and
    /// messages, and every command returns this).
    Study(Box<ridesweep_study::Error>),
    /// A bad option of the command line (exit code 2).
    Usage(UsageError),
}

/// The result of a command: its exit code, or why it failed.
pub type Result<T, E = Failure> = std::result::Result<T, E>;

impl<E: Into<ridesweep_study::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure::Study(Box::new(e.into()))
    }
}

impl From<UsageError> for Failure {
    fn from(e: UsageError) -> Self {
        Failure::Usage(e)
    }
}

impl Failure {
    /// The documented exit code of this failure: the one place that maps errors to codes.
    pub fn exit(&self) -> Exit {
        match self {
            Failure::Usage(_) => Exit::Usage,
            Failure::Study(e) => match e.exit_class() {
                ridesweep_study::ExitClass::Failed => Exit::Failed,
                ridesweep_study::ExitClass::Usage => Exit::Usage,
                ridesweep_study::ExitClass::Conflict => Exit::Conflict,
                ridesweep_study::ExitClass::Io => Exit::Io,
            },
        }
    }

    /// Whether stdout was closed by its reader (`| head`): the output ends quietly.
    pub fn is_broken_pipe(&self) -> bool {
        matches!(self, Failure::Study(e) if e.is_broken_pipe())
    }

    /// The message: the error and each of its causes, each printed only once (the typed
    /// errors already include most of their causes).
    pub fn message(&self) -> String {
        let top: &(dyn std::error::Error + 'static) = match self {
            Failure::Study(e) => e.as_ref(),
            Failure::Usage(e) => e,
        };
        let mut msg = top.to_string();
        let mut cause = top.source();
        while let Some(c) = cause {
            let text = c.to_string();
            if !msg.contains(&text) {
                msg.push_str(": ");
                msg.push_str(&text);
            }
            cause = c.source();
        }
        msg
    }
}

/// A usage error raised by the command line itself (exit code 2).
#[derive(Debug)]
pub struct UsageError(pub String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}
