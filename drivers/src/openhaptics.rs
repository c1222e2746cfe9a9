//! Phantom / Touch through the OpenHaptics HD API (feature `openhaptics`),
//! loaded at run time with `libloading`: the build needs no SDK.
//!
//! Calls (SensAble/3D Systems `hd.h`): `hdInitDevice(HD_DEFAULT_DEVICE)`,
//! `hdStartScheduler`, `hdEnable(HD_FORCE_OUTPUT)` on activation, then
//! frame-based polling: `hdBeginFrame`, `hdGetDoublev(HD_CURRENT_POSITION
//! / HD_CURRENT_VELOCITY)`, `hdGetIntegerv(HD_CURRENT_BUTTONS)`,
//! `hdSetDoublev(HD_CURRENT_FORCE)`, `hdEndFrame`; every group of calls is
//! checked with `hdGetError` (`HDErrorInfo { errorCode, internalErrorCode,
//! hHD }` returned by value). Constant values from `hdDefines.h`
//! (OpenHaptics 3.00): listed below. The HD API works in mm, mm/s and N;
//! the trait in m, m/s and N.
//!
//! Not tried on a device: OpenHaptics documents frames inside scheduler
//! callbacks (the 1 kHz servo thread); polling frames from the loop's own
//! thread, as here, is what the brief asked and what the fake library
//! allows, and a real device may report `HD_ILLEGAL_BEGIN` for it (then
//! the driver needs an `hdScheduleAsynchronous` servo callback, not built).

use core::fmt;
use std::ffi::{c_char, c_double, c_int, c_uint};
use std::path::{Path, PathBuf};

use nalgebra::Vector3;

use crate::actuator_work::ActuatorWork;
use crate::error::{Error, ErrorKind, ErrorType};
use crate::lifecycle::{Lifecycle, LifecycleState, State, TransitionError};
use crate::traits::{HapticDevice, HapticLimits, HapticReading};
use crate::validate::{self, Invalid, Monotonic};

/// `HD_SUCCESS`.
pub const HD_SUCCESS: u32 = 0x0000;
/// `HD_INVALID_ENUM`.
pub const HD_INVALID_ENUM: u32 = 0x0100;
/// `HD_INVALID_OPERATION`.
pub const HD_INVALID_OPERATION: u32 = 0x0102;
/// `HD_EXCEEDED_MAX_FORCE`.
pub const HD_EXCEEDED_MAX_FORCE: u32 = 0x0201;
/// `HD_DEVICE_FAULT`.
pub const HD_DEVICE_FAULT: u32 = 0x0300;
/// `HD_COMM_ERROR`.
pub const HD_COMM_ERROR: u32 = 0x0302;
/// `HD_ILLEGAL_BEGIN`.
pub const HD_ILLEGAL_BEGIN: u32 = 0x0400;
/// `HD_CURRENT_BUTTONS`.
pub const HD_CURRENT_BUTTONS: u32 = 0x2000;
/// `HD_CURRENT_POSITION` (3 doubles, mm).
pub const HD_CURRENT_POSITION: u32 = 0x2050;
/// `HD_CURRENT_VELOCITY` (3 doubles, mm/s).
pub const HD_CURRENT_VELOCITY: u32 = 0x2051;
/// `HD_NOMINAL_MAX_FORCE` (1 double, N).
pub const HD_NOMINAL_MAX_FORCE: u32 = 0x2603;
/// `HD_CURRENT_FORCE` (3 doubles, N).
pub const HD_CURRENT_FORCE: u32 = 0x2700;
/// `HD_FORCE_OUTPUT`.
pub const HD_FORCE_OUTPUT: u32 = 0x4000;
/// `HD_INVALID_HANDLE`.
pub const HD_INVALID_HANDLE: u32 = 0xFFFF_FFFF;
/// The library's usual name on Linux.
pub const DEFAULT_LIBRARY: &str = "libHD.so";

/// `HDErrorInfo`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct HdErrorInfo {
    error_code: c_uint,
    internal_error_code: c_int,
    hhd: c_uint,
}

/// A library path kept inside `Copy` errors: its last 62 bytes (the
/// file name survives), prefixed with `…` when cut.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct PathText {
    buf: [u8; 62],
    len: u8,
    cut: bool,
}

impl PathText {
    /// The tail of `s` that fits.
    pub fn new(s: &str) -> Self {
        let mut start = s.len().saturating_sub(62);
        while !s.is_char_boundary(start) {
            start += 1;
        }
        let tail = &s.as_bytes()[start..];
        let mut buf = [0u8; 62];
        buf[..tail.len()].copy_from_slice(tail);
        Self {
            buf,
            len: tail.len() as u8,
            cut: start > 0,
        }
    }

    /// The kept text (without the `…`).
    pub fn as_str(&self) -> &str {
        core::str::from_utf8(&self.buf[..usize::from(self.len)]).unwrap_or("")
    }
}

impl fmt::Debug for PathText {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(&self.to_string(), f)
    }
}

impl fmt::Display for PathText {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.cut {
            f.write_str("…")?;
        }
        f.write_str(self.as_str())
    }
}

/// Why the dynamic loader refused the library (from its message).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoadCause {
    /// The file (or a library it needs) does not exist.
    NotFound,
    /// Not a shared library for this machine (wrong ELF class, bad header).
    NotALibrary,
    /// No permission to read it.
    PermissionDenied,
    /// Another loader error.
    Other,
}

impl LoadCause {
    fn classify(msg: &str) -> Self {
        if msg.contains("No such file") {
            Self::NotFound
        } else if msg.contains("ELF") || msg.contains("file too short") {
            Self::NotALibrary
        } else if msg.contains("Permission denied") {
            Self::PermissionDenied
        } else {
            Self::Other
        }
    }
}

impl fmt::Display for LoadCause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NotFound => {
                "no such file, or a library it needs is missing (OpenHaptics installed? LD_LIBRARY_PATH?)"
            }
            Self::NotALibrary => "not a shared library for this machine",
            Self::PermissionDenied => "permission denied",
            Self::Other => "the dynamic loader refused it",
        })
    }
}

/// What an OpenHaptics operation can fail with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OpenHapticsError {
    /// The library could not be loaded: its path and the loader's cause.
    Load {
        /// The library path tried.
        path: PathText,
        /// What the dynamic loader said, classified.
        cause: LoadCause,
    },
    /// The library lacks a symbol of the HD API.
    MissingSymbol(&'static str),
    /// An HD call reported an error through `hdGetError`.
    Hd {
        /// The call group that failed.
        call: &'static str,
        /// The `HD_` error code.
        code: u32,
        /// The device's internal code.
        internal: i32,
    },
    /// A reading out of the workspace or non-finite, a force too large, or
    /// bad cycle arguments.
    Invalid(Invalid),
    /// Commanded while not active.
    NotActive(State),
    /// A lifecycle transition not allowed from the current state.
    Transition(TransitionError),
}

/// The name of an `HD_` error code.
pub fn hd_error_name(code: u32) -> &'static str {
    match code {
        0x0000 => "HD_SUCCESS",
        0x0100 => "HD_INVALID_ENUM",
        0x0101 => "HD_INVALID_VALUE",
        0x0102 => "HD_INVALID_OPERATION",
        0x0103 => "HD_INVALID_INPUT_TYPE",
        0x0104 => "HD_BAD_HANDLE",
        0x0200 => "HD_WARM_MOTORS",
        0x0201 => "HD_EXCEEDED_MAX_FORCE",
        0x0202 => "HD_EXCEEDED_MAX_FORCE_IMPULSE",
        0x0203 => "HD_EXCEEDED_MAX_VELOCITY",
        0x0204 => "HD_FORCE_ERROR",
        0x0300 => "HD_DEVICE_FAULT",
        0x0301 => "HD_DEVICE_ALREADY_INITIATED",
        0x0302 => "HD_COMM_ERROR",
        0x0303 => "HD_COMM_CONFIG_ERROR",
        0x0304 => "HD_TIMER_ERROR",
        0x0400 => "HD_ILLEGAL_BEGIN",
        0x0401 => "HD_ILLEGAL_END",
        0x0402 => "HD_FRAME_ERROR",
        0x0500 => "HD_INVALID_PRIORITY",
        0x0501 => "HD_SCHEDULER_FULL",
        0x0600 => "HD_INVALID_LICENSE",
        _ => "unknown HD error",
    }
}

impl fmt::Display for OpenHapticsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Phantom/Touch (OpenHaptics HD): ")?;
        match self {
            Self::Load { path, cause } => write!(f, "cannot load {path}: {cause}"),
            Self::MissingSymbol(s) => write!(f, "the HD library has no symbol {s}"),
            Self::Hd {
                call,
                code,
                internal,
            } => write!(
                f,
                "{call} failed: {} (0x{code:04x}, internal {internal})",
                hd_error_name(*code)
            ),
            Self::Invalid(e) => write!(f, "{e}"),
            Self::NotActive(s) => write!(f, "not allowed in state {s:?}"),
            Self::Transition(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for OpenHapticsError {}

impl Error for OpenHapticsError {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Load { .. } => ErrorKind::Disconnected,
            Self::MissingSymbol(_) => ErrorKind::Other,
            Self::Hd { code, .. } => match code {
                0x0300..=0x0304 => ErrorKind::Disconnected,
                0x0200..=0x0204 => ErrorKind::OutOfRange,
                _ => ErrorKind::Other,
            },
            Self::Invalid(e) => e.kind(),
            Self::NotActive(_) | Self::Transition(_) => ErrorKind::NotActive,
        }
    }
}

crate::error::lifecycle_and_validation_errors!(OpenHapticsError);

type FnInit = unsafe extern "C" fn(*const c_char) -> c_uint;
type FnHandle = unsafe extern "C" fn(c_uint);
type FnEnum = unsafe extern "C" fn(c_uint);
type FnVoid = unsafe extern "C" fn();
type FnGetD = unsafe extern "C" fn(c_uint, *mut c_double);
type FnGetI = unsafe extern "C" fn(c_uint, *mut c_int);
type FnSetD = unsafe extern "C" fn(c_uint, *const c_double);
type FnErr = unsafe extern "C" fn() -> HdErrorInfo;

/// The resolved HD API; the function pointers live as long as `_lib`.
struct Api {
    init_device: FnInit,
    disable_device: FnHandle,
    enable: FnEnum,
    disable: FnEnum,
    start_scheduler: FnVoid,
    stop_scheduler: FnVoid,
    begin_frame: FnHandle,
    end_frame: FnHandle,
    get_doublev: FnGetD,
    get_integerv: FnGetI,
    set_doublev: FnSetD,
    get_error: FnErr,
    _lib: libloading::Library,
}

impl Api {
    fn load(path: &Path) -> Result<Self, OpenHapticsError> {
        // SAFETY: loading a shared library runs its initialisers; the HD
        // library (or the fake) is trusted like any linked dependency.
        let lib =
            unsafe { libloading::Library::new(path) }.map_err(|e| OpenHapticsError::Load {
                path: PathText::new(&path.to_string_lossy()),
                cause: LoadCause::classify(&e.to_string()),
            })?;
        macro_rules! sym {
            ($name:literal, $ty:ty) => {{
                // SAFETY: the symbol has the C signature of `hd.h`.
                let s: Result<libloading::Symbol<'_, $ty>, _> =
                    unsafe { lib.get(concat!($name, "\0").as_bytes()) };
                *s.map_err(|_| OpenHapticsError::MissingSymbol($name))?
            }};
        }
        Ok(Self {
            init_device: sym!("hdInitDevice", FnInit),
            disable_device: sym!("hdDisableDevice", FnHandle),
            enable: sym!("hdEnable", FnEnum),
            disable: sym!("hdDisable", FnEnum),
            start_scheduler: sym!("hdStartScheduler", FnVoid),
            stop_scheduler: sym!("hdStopScheduler", FnVoid),
            begin_frame: sym!("hdBeginFrame", FnHandle),
            end_frame: sym!("hdEndFrame", FnHandle),
            get_doublev: sym!("hdGetDoublev", FnGetD),
            get_integerv: sym!("hdGetIntegerv", FnGetI),
            set_doublev: sym!("hdSetDoublev", FnSetD),
            get_error: sym!("hdGetError", FnErr),
            _lib: lib,
        })
    }

    /// Drain the error stack (bounded); the first error is reported.
    fn check(&self, call: &'static str) -> Result<(), OpenHapticsError> {
        let mut first = None;
        for _ in 0..16 {
            // SAFETY: `hdGetError` takes no arguments.
            let e = unsafe { (self.get_error)() };
            if e.error_code == HD_SUCCESS {
                break;
            }
            first.get_or_insert(OpenHapticsError::Hd {
                call,
                code: e.error_code,
                internal: e.internal_error_code,
            });
        }
        first.map_or(Ok(()), Err)
    }
}

/// Workspace and force limits of the device.
#[derive(Debug, Clone, PartialEq)]
pub struct OpenHapticsConfig {
    /// The HD library to load (`libHD.so`, or a full path).
    pub library: PathBuf,
    /// Largest force, N (per axis); the smaller of this and the device's
    /// `HD_NOMINAL_MAX_FORCE` is used.
    pub max_force: f64,
    /// Workspace centre, m (device frame).
    pub workspace_center: Vector3<f64>,
    /// Workspace half extent, m; a reading beyond it by more than 50 % is
    /// refused as implausible.
    pub workspace_half_extent: Vector3<f64>,
    /// Largest plausible tip speed per axis, m/s.
    pub max_speed: f64,
}

impl OpenHapticsConfig {
    /// A Touch / Phantom Omni: 3.3 N, a 160 × 120 × 120 mm workspace around
    /// the origin, 5 m/s.
    pub fn touch(library: impl Into<PathBuf>) -> Self {
        Self {
            library: library.into(),
            max_force: 3.3,
            workspace_center: Vector3::zeros(),
            workspace_half_extent: Vector3::new(0.08, 0.06, 0.06),
            max_speed: 5.0,
        }
    }
}

/// A Phantom/Touch through the HD API, behind [`HapticDevice`].
pub struct OpenHaptics {
    config: OpenHapticsConfig,
    api: Option<Api>,
    handle: c_uint,
    max_force: f64,
    life: LifecycleState,
    clock: Monotonic,
    work: ActuatorWork,
}

impl fmt::Debug for OpenHaptics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("OpenHaptics")
            .field("library", &self.config.library)
            .field("state", &self.life.state())
            .finish_non_exhaustive()
    }
}

impl OpenHaptics {
    /// A device through `config.library`, loaded by `configure`.
    pub fn new(config: OpenHapticsConfig) -> Self {
        let max_force = if config.max_force.is_finite() && config.max_force > 0.0 {
            config.max_force
        } else {
            3.3
        };
        Self {
            config,
            api: None,
            handle: HD_INVALID_HANDLE,
            max_force,
            life: LifecycleState::new(),
            clock: Monotonic::new(),
            work: ActuatorWork::default(),
        }
    }

    fn api(&self) -> Result<&Api, OpenHapticsError> {
        self.api
            .as_ref()
            .ok_or(OpenHapticsError::NotActive(self.life.state()))
    }

    /// One frame setting `force` (N).
    /// One frame that reads the tip and sets `force`: the amplifier holds
    /// it from there on, which the actuator's work books (unknown if the
    /// frame failed).
    fn force_frame(&mut self, force: &[f64; 3]) -> Result<(), OpenHapticsError> {
        let api = self.api()?;
        let mut p = [f64::NAN; 3];
        // SAFETY: valid handle; `p` and `force` hold the 3 doubles
        // HD_CURRENT_POSITION and HD_CURRENT_FORCE take.
        unsafe {
            (api.begin_frame)(self.handle);
            (api.get_doublev)(HD_CURRENT_POSITION, p.as_mut_ptr());
            (api.set_doublev)(HD_CURRENT_FORCE, force.as_ptr());
            (api.end_frame)(self.handle);
        }
        let done = api.check("hdSetDoublev(HD_CURRENT_FORCE)");
        let q = Vector3::from(p) * 1e-3;
        if done.is_ok() && q.iter().all(|v| v.is_finite()) {
            self.work.holds(&q, &Vector3::from(*force));
        } else {
            self.work.unknown();
        }
        done
    }

    fn shutdown(&mut self) {
        if let Some(api) = self.api.take() {
            // SAFETY: plain calls on the handle `hdInitDevice` returned.
            unsafe {
                (api.disable)(HD_FORCE_OUTPUT);
                (api.stop_scheduler)();
                (api.disable_device)(self.handle);
            }
            let _ = api.check("shutdown");
        }
        self.handle = HD_INVALID_HANDLE;
    }
}

impl Drop for OpenHaptics {
    fn drop(&mut self) {
        self.shutdown();
    }
}

impl ErrorType for OpenHaptics {
    type Error = OpenHapticsError;
}

impl Lifecycle for OpenHaptics {
    fn state(&self) -> State {
        self.life.state()
    }

    /// Loads the library, initialises the default device, starts the
    /// scheduler and reads `HD_NOMINAL_MAX_FORCE`.
    fn configure(&mut self) -> Result<(), OpenHapticsError> {
        self.life.check(State::Inactive)?;
        let api = Api::load(&self.config.library)?;
        // SAFETY: HD_DEFAULT_DEVICE is NULL.
        let h = unsafe { (api.init_device)(core::ptr::null()) };
        api.check("hdInitDevice")?;
        if h == HD_INVALID_HANDLE {
            return Err(OpenHapticsError::Hd {
                call: "hdInitDevice",
                code: HD_DEVICE_FAULT,
                internal: 0,
            });
        }
        // SAFETY: no arguments.
        unsafe { (api.start_scheduler)() };
        if let Err(e) = api.check("hdStartScheduler") {
            // SAFETY: the handle just initialised.
            unsafe { (api.disable_device)(h) };
            return Err(e);
        }
        let mut nominal = [f64::NAN; 3];
        // SAFETY: HD_NOMINAL_MAX_FORCE writes one double (room for 3).
        unsafe { (api.get_doublev)(HD_NOMINAL_MAX_FORCE, nominal.as_mut_ptr()) };
        if api.check("hdGetDoublev(HD_NOMINAL_MAX_FORCE)").is_ok()
            && nominal[0].is_finite()
            && nominal[0] > 0.0
        {
            self.max_force = self.max_force.min(nominal[0]);
        }
        self.handle = h;
        self.api = Some(api);
        Ok(self.life.go(State::Inactive)?)
    }

    /// `hdEnable(HD_FORCE_OUTPUT)`.
    fn activate(&mut self) -> Result<(), OpenHapticsError> {
        self.life.check(State::Active)?;
        let api = self.api()?;
        // SAFETY: a plain enable.
        unsafe { (api.enable)(HD_FORCE_OUTPUT) };
        api.check("hdEnable(HD_FORCE_OUTPUT)")?;
        Ok(self.life.go(State::Active)?)
    }

    /// Zero force, then `hdDisable(HD_FORCE_OUTPUT)`.
    fn deactivate(&mut self) -> Result<(), OpenHapticsError> {
        self.life.go(State::Inactive)?;
        let zero = self.force_frame(&[0.0; 3]);
        let api = self.api()?;
        // SAFETY: a plain disable.
        unsafe { (api.disable)(HD_FORCE_OUTPUT) };
        zero.and(api.check("hdDisable(HD_FORCE_OUTPUT)"))
    }

    /// Zero force if active, stops the scheduler, releases the device.
    fn finalize(&mut self) -> Result<(), OpenHapticsError> {
        let was_active = self.life.is_active();
        self.life.go(State::Finalized)?;
        if was_active {
            let _ = self.force_frame(&[0.0; 3]);
        }
        self.shutdown();
        Ok(())
    }
}

impl HapticDevice for OpenHaptics {
    fn limits(&self) -> HapticLimits {
        HapticLimits {
            max_force: self.max_force,
            workspace_center: self.config.workspace_center,
            workspace_half_extent: self.config.workspace_half_extent,
        }
    }

    /// One frame: position (mm → m), velocity (mm/s → m/s), buttons.
    fn read(&mut self, time: f64, period: f64) -> Result<HapticReading, OpenHapticsError> {
        if !self.life.is_readable() {
            return Err(OpenHapticsError::NotActive(self.life.state()));
        }
        validate::cycle(time, period)?;
        let api = self.api()?;
        let mut p = [f64::NAN; 3];
        let mut v = [f64::NAN; 3];
        let mut b: c_int = 0;
        // SAFETY: valid handle; each buffer has the size its parameter takes.
        unsafe {
            (api.begin_frame)(self.handle);
            (api.get_doublev)(HD_CURRENT_POSITION, p.as_mut_ptr());
            (api.get_doublev)(HD_CURRENT_VELOCITY, v.as_mut_ptr());
            (api.get_integerv)(HD_CURRENT_BUTTONS, &mut b);
            (api.end_frame)(self.handle);
        }
        api.check("hdBeginFrame/hdGetDoublev/hdEndFrame")?;
        let position = Vector3::from(p) * 1e-3;
        let velocity = Vector3::from(v) * 1e-3;
        validate::all_finite(position.iter().chain(velocity.iter()))?;
        let off = position - self.config.workspace_center;
        for (o, h) in off.iter().zip(self.config.workspace_half_extent.iter()) {
            validate::in_range(*o, -1.5 * h, 1.5 * h)?;
        }
        validate::all_within(velocity.iter(), self.config.max_speed)?;
        let t = self.clock.check(time)?;
        Ok(HapticReading {
            t,
            position,
            velocity,
            buttons: b as u32,
            // The servo loop's amplifier does not say when it lets go;
            // the forces this driver wrote and the positions it read
            // between them say what it applied.
            released_at: None,
            actuator_work: self.work.at(&position),
        })
    }

    /// One frame with `hdSetDoublev(HD_CURRENT_FORCE)`; refused (nothing
    /// sent) unless active, finite and within `max_force` per axis.
    fn write(
        &mut self,
        time: f64,
        period: f64,
        force: &Vector3<f64>,
    ) -> Result<(), OpenHapticsError> {
        if !self.life.is_active() {
            return Err(OpenHapticsError::NotActive(self.life.state()));
        }
        validate::cycle(time, period)?;
        validate::all_within(force.iter(), self.max_force)?;
        self.force_frame(&[force.x, force.y, force.z])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fake library built as a dev-dependency: next to the test
    /// executable (`target/<profile>/deps/`) or one directory up.
    fn fake_library() -> PathBuf {
        let exe = std::env::current_exe().expect("test executable path");
        let mut dirs = Vec::new();
        if let Some(d) = exe.parent() {
            dirs.push(d.to_path_buf());
            if let Some(up) = d.parent() {
                dirs.push(up.to_path_buf());
            }
        }
        for d in dirs {
            let p = d.join("libfake_hd.so");
            if p.exists() {
                return p;
            }
        }
        panic!("libfake_hd.so not found next to {}", exe.display());
    }

    struct Fake {
        _lib: libloading::Library,
        reset: unsafe extern "C" fn(c_uint),
        count: unsafe extern "C" fn() -> u64,
        force: unsafe extern "C" fn(u64, *mut c_double) -> c_int,
        flags: unsafe extern "C" fn() -> c_int,
    }

    impl Fake {
        fn open(path: &Path) -> Self {
            // SAFETY: the workspace's own fake library; signatures match
            // its exports.
            unsafe {
                let lib = libloading::Library::new(path).unwrap();
                let reset = *lib.get(b"fakeHdReset\0").unwrap();
                let count = *lib.get(b"fakeHdForceCount\0").unwrap();
                let force = *lib.get(b"fakeHdForce\0").unwrap();
                let flags = *lib.get(b"fakeHdFlags\0").unwrap();
                Self {
                    _lib: lib,
                    reset,
                    count,
                    force,
                    flags,
                }
            }
        }
        fn reset(&self, fail: u32) {
            // SAFETY: plain call.
            unsafe { (self.reset)(fail) }
        }
        fn forces(&self) -> Vec<[f64; 3]> {
            // SAFETY: plain calls; `out` has 3 doubles.
            unsafe {
                (0..(self.count)())
                    .map(|i| {
                        let mut out = [0.0; 3];
                        assert_eq!((self.force)(i, out.as_mut_ptr()), 1);
                        out
                    })
                    .collect()
            }
        }
        fn flags(&self) -> i32 {
            // SAFETY: plain call.
            unsafe { (self.flags)() }
        }
    }

    // One test owns the fake device (its state is process-global).
    #[test]
    fn fake_libhd_positions_forces_errors() {
        let path = fake_library();
        let fake = Fake::open(&path);
        fake.reset(HD_SUCCESS);
        let mut d = OpenHaptics::new(OpenHapticsConfig::touch(&path));
        let f = Vector3::new(0.5, -1.0, 2.0);
        assert_eq!(
            d.write(0.0, 0.001, &f).unwrap_err().kind(),
            ErrorKind::NotActive
        );
        d.configure().unwrap();
        assert_eq!(fake.flags() & 0b101, 0b101, "initialised, scheduler on");
        assert_eq!(d.limits().max_force, 3.3);

        // Frames 1..=3: the tip moves 1 mm/frame along x; button 1 from frame 3.
        for k in 1..=3 {
            let r = d.read(f64::from(k) * 1e-3, 1e-3).unwrap();
            let want = Vector3::new(10.0 + f64::from(k), 20.0, 30.0 - 0.5 * f64::from(k)) * 1e-3;
            assert!((r.position - want).norm() < 1e-12, "{k}: {:?}", r.position);
            assert!((r.velocity - Vector3::new(1.0, 0.0, -0.5)).norm() < 1e-12);
            assert_eq!(r.buttons, u32::from(k >= 3));
            assert_eq!(r.actuator_work, None, "no force written yet");
        }
        // Time going back is refused.
        assert!(d.read(0.0, 1e-3).is_err());

        // Inactive: no force sent.
        assert!(d.write(0.004, 1e-3, &f).is_err());
        d.activate().unwrap();
        assert_eq!(fake.flags() & 0b010, 0b010, "force output enabled");
        for bad in [
            Vector3::new(f64::NAN, 0.0, 0.0),
            Vector3::new(0.0, 0.0, 3.4),
            Vector3::new(f64::INFINITY, 0.0, 0.0),
        ] {
            assert!(d.write(0.004, 1e-3, &bad).is_err());
        }
        assert!(
            fake.forces().is_empty(),
            "refused forces never reach the device"
        );
        d.write(0.004, 1e-3, &f).unwrap();
        // The force written in frame 5 held up to the read in frame 6: the
        // tip moved (1, 0, −0.5) mm, f·Δq = (0.5 − 1.0) mJ.
        let r = d.read(0.0045, 1e-3).unwrap();
        let w = r.actuator_work.expect("booked once a force was written");
        assert!((w + 0.5e-3).abs() < 1e-15, "actuator work {w}");
        d.write(0.005, 1e-3, &(-f)).unwrap();
        assert_eq!(fake.forces(), vec![[0.5, -1.0, 2.0], [-0.5, 1.0, -2.0]]);

        // Deactivation sends zero force and disables output.
        d.deactivate().unwrap();
        assert_eq!(fake.forces().last(), Some(&[0.0, 0.0, 0.0]));
        assert_eq!(fake.flags() & 0b010, 0);
        d.finalize().unwrap();
        assert_eq!(fake.flags(), 0, "scheduler stopped, device released");

        // A device that does not answer: hdInitDevice fails, named cause.
        fake.reset(HD_COMM_ERROR);
        let mut d = OpenHaptics::new(OpenHapticsConfig::touch(&path));
        let e = d.configure().unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Disconnected);
        assert_eq!(
            e.to_string(),
            "Phantom/Touch (OpenHaptics HD): hdInitDevice failed: HD_COMM_ERROR (0x0302, internal 0)"
        );
        assert_eq!(d.state(), State::Unconfigured);
    }

    #[test]
    fn absent_library_names_path_and_cause() {
        let mut d = OpenHaptics::new(OpenHapticsConfig::touch(
            "/nonexistent/teleop/libHD-missing.so",
        ));
        let e = d.configure().unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Disconnected);
        let s = e.to_string();
        assert!(
            s.starts_with(
                "Phantom/Touch (OpenHaptics HD): cannot load /nonexistent/teleop/libHD-missing.so: "
            ),
            "{s}"
        );
        assert!(s.contains("no such file"), "{s}");
        assert_eq!(d.state(), State::Unconfigured);
    }

    #[test]
    fn error_names_and_path_truncation() {
        assert_eq!(hd_error_name(HD_ILLEGAL_BEGIN), "HD_ILLEGAL_BEGIN");
        assert_eq!(hd_error_name(0x1234), "unknown HD error");
        let long = format!("/{}/libHD.so", "é".repeat(100));
        let t = PathText::new(&long);
        assert!(t.as_str().ends_with("/libHD.so") && t.as_str().len() <= 62);
        assert!(t.to_string().starts_with('…'));
        assert_eq!(PathText::new("libHD.so").to_string(), "libHD.so");
        assert_eq!(
            LoadCause::classify("x: wrong ELF class: ELFCLASS32"),
            LoadCause::NotALibrary
        );
    }
}
