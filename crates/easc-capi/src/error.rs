//! Status codes, the per-thread last error, and the guard every entry point runs in.

use std::cell::RefCell;
use std::fmt::{self, Write};
use std::os::raw::c_char;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// What a call did. `EASC_STATUS_OK` is 0; on any other value the call changed nothing and
/// `easc_last_error()` says what and where.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EascStatus {
    /// Success.
    Ok = 0,
    /// A required pointer argument is NULL.
    NullPointer = 1,
    /// A number of degrees of freedom that does not match the handle's, or is unsupported.
    WrongDof = 2,
    /// A signal or message at tick time is non-finite or outside its run-time range
    /// (`easc_core::limits`).
    InvalidSignal = 3,
    /// A parameter (of the model or an argument) is outside its domain or range.
    InvalidParameter = 4,
    /// The model does not conform to the model language (every diagnostic is in the last
    /// error, as `file:line:col: error[CODE]: message`).
    InvalidModel = 5,
    /// A file cannot be read.
    Io = 6,
    /// A request would not fit in memory or exceeds a stated limit.
    TooLarge = 7,
    /// An internal error (a panic inside easc, caught at the ABI); the handle is poisoned.
    Internal = 8,
    /// The handle was poisoned by an earlier internal error; only its `*_free` is allowed.
    Poisoned = 9,
}

impl EascStatus {
    /// Lower-case name (`easc_status_name`).
    pub const fn name(self) -> &'static str {
        match self {
            EascStatus::Ok => "ok",
            EascStatus::NullPointer => "null_pointer",
            EascStatus::WrongDof => "wrong_dof",
            EascStatus::InvalidSignal => "invalid_signal",
            EascStatus::InvalidParameter => "invalid_parameter",
            EascStatus::InvalidModel => "invalid_model",
            EascStatus::Io => "io",
            EascStatus::TooLarge => "too_large",
            EascStatus::Internal => "internal",
            EascStatus::Poisoned => "poisoned",
        }
    }
}

/// Why a call failed; written into the last-error buffer without allocating (the core's
/// tick-time errors hold only `'static` data).
pub(crate) enum Fail {
    /// A core error (construction or tick time).
    Core(easc_core::Error),
    /// A NULL pointer argument, by name.
    Null(&'static str),
    /// A DOF mismatch: `what` has `got` entries, the handle `expected`.
    Dof {
        what: &'static str,
        got: usize,
        expected: usize,
    },
    /// An argument outside its set: `what` = `value`, expected `expected`.
    Arg {
        what: &'static str,
        value: u64,
        expected: &'static str,
    },
    /// A non-finite value in a message field (`what[dof]`).
    NonFinite { what: &'static str, dof: usize },
    /// A negative value in a message field that cannot be negative.
    Negative { what: &'static str, value: f64 },
    /// A handle poisoned by an earlier internal error, by name.
    Poisoned(&'static str),
    /// Any other message (construction time: a file, a model's diagnostics).
    Text(EascStatus, String),
}

impl Fail {
    fn status(&self) -> EascStatus {
        match self {
            Fail::Core(e) => match e {
                easc_core::Error::InvalidParameter { .. } | easc_core::Error::OutOfRange { .. } => {
                    EascStatus::InvalidParameter
                }
                easc_core::Error::TooLarge { .. } => EascStatus::TooLarge,
                _ => EascStatus::InvalidSignal,
            },
            Fail::Null(_) => EascStatus::NullPointer,
            Fail::Dof { .. } => EascStatus::WrongDof,
            Fail::Arg { .. } => EascStatus::InvalidParameter,
            Fail::NonFinite { .. } | Fail::Negative { .. } => EascStatus::InvalidSignal,
            Fail::Poisoned(_) => EascStatus::Poisoned,
            Fail::Text(s, _) => *s,
        }
    }
}

impl From<easc_core::Error> for Fail {
    fn from(e: easc_core::Error) -> Self {
        Fail::Core(e)
    }
}

impl fmt::Display for Fail {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Fail::Core(e) => write!(f, "{e} ({})", e.kind()),
            Fail::Null(what) => write!(f, "`{what}` is NULL"),
            Fail::Dof {
                what,
                got,
                expected,
            } => write!(
                f,
                "`{what}` has {got} degrees of freedom, the handle has {expected}"
            ),
            Fail::Arg {
                what,
                value,
                expected,
            } => write!(
                f,
                "invalid argument `{what}` = {value}: expected {expected}"
            ),
            Fail::NonFinite { what, dof } => {
                write!(f, "non-finite `{what}` at degree of freedom {dof}")
            }
            Fail::Negative { what, value } => {
                write!(
                    f,
                    "`{what}` = {value} is negative: expected an energy >= 0 [J]"
                )
            }
            Fail::Poisoned(what) => write!(
                f,
                "`{what}` was poisoned by an earlier internal error; only its free is allowed"
            ),
            Fail::Text(_, s) => f.write_str(s),
        }
    }
}

/// Capacity of the last-error buffer, NUL included (longer messages are cut at a character
/// boundary).
const ERROR_CAPACITY: usize = 4096;

struct ErrorBuffer {
    bytes: [u8; ERROR_CAPACITY],
    len: usize,
}

impl Write for ErrorBuffer {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let room = ERROR_CAPACITY - 1 - self.len;
        let mut n = s.len().min(room);
        while !s.is_char_boundary(n) {
            n -= 1;
        }
        self.bytes[self.len..self.len + n].copy_from_slice(&s.as_bytes()[..n]);
        self.len += n;
        Ok(())
    }
}

thread_local! {
    static LAST_ERROR: RefCell<ErrorBuffer> = const {
        RefCell::new(ErrorBuffer { bytes: [0; ERROR_CAPACITY], len: 0 })
    };
}

fn set_last_error(function: &str, what: &dyn fmt::Display) {
    LAST_ERROR.with(|b| {
        let mut b = b.borrow_mut();
        b.len = 0;
        let _ = write!(b, "{function}: {what}");
        let n = b.len;
        b.bytes[n] = 0;
    });
}

fn clear_last_error() {
    LAST_ERROR.with(|b| {
        let mut b = b.borrow_mut();
        b.len = 0;
        b.bytes[0] = 0;
    });
}

/// The message of the last call on this thread that failed, NUL-terminated UTF-8: the function,
/// then what was wrong and where (`easc_loop_tick: non-finite feedback signal at degree of
/// freedom 0 in loop layer (non_finite_signal)`). The empty string after a call that
/// succeeded. The pointer stays valid until the next easc call on this thread.
#[no_mangle]
pub extern "C" fn easc_last_error() -> *const c_char {
    LAST_ERROR.with(|b| b.borrow().bytes.as_ptr() as *const c_char)
}

/// The lower-case name of a status code (`"wrong_dof"`), a static NUL-terminated string;
/// `"unknown"` for a value that is not an `EascStatus`.
#[no_mangle]
pub extern "C" fn easc_status_name(status: u32) -> *const c_char {
    const NAMES: [&[u8]; 10] = [
        b"ok\0",
        b"null_pointer\0",
        b"wrong_dof\0",
        b"invalid_signal\0",
        b"invalid_parameter\0",
        b"invalid_model\0",
        b"io\0",
        b"too_large\0",
        b"internal\0",
        b"poisoned\0",
    ];
    NAMES
        .get(status as usize)
        .copied()
        .unwrap_or(b"unknown\0")
        .as_ptr() as *const c_char
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> &str {
    if let Some(s) = p.downcast_ref::<&str>() {
        s
    } else if let Some(s) = p.downcast_ref::<String>() {
        s
    } else {
        "unknown panic"
    }
}

/// Run one entry point: clear the last error, run `f` with any panic caught, turn its result
/// into a status and the last error. `poison` is set when `f` panicked.
pub(crate) fn guard(
    function: &'static str,
    poison: Option<&mut bool>,
    f: impl FnOnce() -> Result<(), Fail>,
) -> EascStatus {
    clear_last_error();
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => EascStatus::Ok,
        Ok(Err(fail)) => {
            set_last_error(function, &fail);
            fail.status()
        }
        Err(p) => {
            if let Some(flag) = poison {
                *flag = true;
            }
            let text = panic_text(p.as_ref());
            set_last_error(
                function,
                &format_args!("internal error: {text} (a bug in easc; the handle is poisoned)"),
            );
            EascStatus::Internal
        }
    }
}

/// [`guard`] for an entry point on a handle: NULL and poisoned handles are refused, a panic
/// poisons the handle.
pub(crate) fn guard_handle<H: Poison>(
    function: &'static str,
    handle: *mut H,
    what: &'static str,
    f: impl FnOnce(&mut H) -> Result<(), Fail>,
) -> EascStatus {
    // SAFETY: the caller passes a handle created by this library (or NULL), used by one
    // thread at a time (the documented contract).
    let Some(h) = (unsafe { handle.as_mut() }) else {
        return guard(function, None, || Err(Fail::Null(what)));
    };
    if h.poisoned() {
        return guard(function, None, || Err(Fail::Poisoned(what)));
    }
    let mut poisoned = false;
    let status = guard(function, Some(&mut poisoned), || f(h));
    if poisoned {
        h.poison();
    }
    status
}

/// A handle that an internal error poisons.
pub(crate) trait Poison {
    fn poisoned(&self) -> bool;
    fn poison(&mut self);
}
