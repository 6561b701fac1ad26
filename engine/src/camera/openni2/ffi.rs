//! OpenNI2's C API (`OniCAPI.h`), loaded at run time from `libOpenNI2.so.0`.
//!
//! Only the reader process (`super::reader`) loads it: nothing in the
//! engine's own process links or calls OpenNI2, so a driver that crashes on
//! a damaged file takes down the reader, not the figure's loop. Loading at
//! run time also means a plain `cargo build` needs no OpenNI2 at all, and a
//! machine without Debian's `libopenni2-0` runs everything but this camera.
//!
//! The types mirror `OniCTypes.h` (OpenNI 2.2): plain C structs, enums as
//! `int`, booleans as `int`.

use std::ffi::{CStr, CString, c_char, c_int, c_void};

/// `ONI_API_VERSION` for OpenNI 2.2.
pub const API_VERSION: c_int = 2 * 1000 + 2;

pub const STATUS_OK: c_int = 0;
pub const STATUS_TIME_OUT: c_int = 102;

pub const SENSOR_COLOR: c_int = 2;
pub const SENSOR_DEPTH: c_int = 3;

pub const PIXEL_DEPTH_1_MM: c_int = 100;
pub const PIXEL_DEPTH_100_UM: c_int = 101;
pub const PIXEL_RGB888: c_int = 200;
pub const PIXEL_YUV422: c_int = 201;
pub const PIXEL_GRAY8: c_int = 202;
pub const PIXEL_YUYV: c_int = 205;

pub const DEVICE_PROPERTY_IMAGE_REGISTRATION: c_int = 5;
pub const DEVICE_PROPERTY_PLAYBACK_SPEED: c_int = 100;
pub const DEVICE_PROPERTY_PLAYBACK_REPEAT_ENABLED: c_int = 101;
pub const STREAM_PROPERTY_HORIZONTAL_FOV: c_int = 1;
pub const STREAM_PROPERTY_VERTICAL_FOV: c_int = 2;
pub const STREAM_PROPERTY_VIDEO_MODE: c_int = 3;
pub const STREAM_PROPERTY_NUMBER_OF_FRAMES: c_int = 8;
pub const IMAGE_REGISTRATION_DEPTH_TO_COLOR: c_int = 1;

pub type DeviceHandle = *mut c_void;
pub type StreamHandle = *mut c_void;

/// `OniVideoMode`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct VideoMode {
    pub pixel_format: c_int,
    pub resolution_x: c_int,
    pub resolution_y: c_int,
    pub fps: c_int,
}

/// `OniDeviceInfo`.
#[repr(C)]
pub struct DeviceInfo {
    pub uri: [c_char; 256],
    pub vendor: [c_char; 256],
    pub name: [c_char; 256],
    pub usb_vendor_id: u16,
    pub usb_product_id: u16,
}

/// `OniFrame`.
#[repr(C)]
pub struct Frame {
    pub data_size: c_int,
    pub data: *mut c_void,
    pub sensor_type: c_int,
    pub timestamp: u64,
    pub frame_index: c_int,
    pub width: c_int,
    pub height: c_int,
    pub video_mode: VideoMode,
    pub cropping_enabled: c_int,
    pub crop_origin_x: c_int,
    pub crop_origin_y: c_int,
    pub stride: c_int,
}

/// The functions skyshow uses, from the loaded library.
/// The library stays loaded for the process's life (it is never closed).
pub struct Api {
    pub initialize: unsafe extern "C" fn(c_int) -> c_int,
    pub shutdown: unsafe extern "C" fn(),
    pub get_extended_error: unsafe extern "C" fn() -> *const c_char,
    pub device_open: unsafe extern "C" fn(*const c_char, *mut DeviceHandle) -> c_int,
    pub device_close: unsafe extern "C" fn(DeviceHandle) -> c_int,
    pub device_get_info: unsafe extern "C" fn(DeviceHandle, *mut DeviceInfo) -> c_int,
    pub device_create_stream: unsafe extern "C" fn(DeviceHandle, c_int, *mut StreamHandle) -> c_int,
    pub device_set_property:
        unsafe extern "C" fn(DeviceHandle, c_int, *const c_void, c_int) -> c_int,
    pub device_get_property:
        unsafe extern "C" fn(DeviceHandle, c_int, *mut c_void, *mut c_int) -> c_int,
    pub device_is_property_supported: unsafe extern "C" fn(DeviceHandle, c_int) -> c_int,
    pub device_is_image_registration_mode_supported:
        unsafe extern "C" fn(DeviceHandle, c_int) -> c_int,
    pub device_enable_depth_color_sync: unsafe extern "C" fn(DeviceHandle) -> c_int,
    pub stream_destroy: unsafe extern "C" fn(StreamHandle),
    pub stream_start: unsafe extern "C" fn(StreamHandle) -> c_int,
    pub stream_stop: unsafe extern "C" fn(StreamHandle),
    pub stream_read_frame: unsafe extern "C" fn(StreamHandle, *mut *mut Frame) -> c_int,
    pub stream_set_property:
        unsafe extern "C" fn(StreamHandle, c_int, *const c_void, c_int) -> c_int,
    pub stream_get_property:
        unsafe extern "C" fn(StreamHandle, c_int, *mut c_void, *mut c_int) -> c_int,
    pub frame_release: unsafe extern "C" fn(*mut Frame),
    pub wait_for_any_stream:
        unsafe extern "C" fn(*mut StreamHandle, c_int, *mut c_int, c_int) -> c_int,
}

/// The library's file names, tried in order.
const LIBRARY_NAMES: [&str; 2] = ["libOpenNI2.so.0", "libOpenNI2.so"];

impl Api {
    /// Loads libOpenNI2 and looks up every function; the reason if it
    /// cannot.
    pub fn load() -> Result<Api, String> {
        let mut why = String::new();
        let mut lib = std::ptr::null_mut();
        for name in LIBRARY_NAMES {
            let c = CString::new(name).expect("a name without NUL");
            // SAFETY: dlopen with a valid C string; the handle is kept for
            // the process's life.
            lib = unsafe { libc::dlopen(c.as_ptr(), libc::RTLD_NOW | libc::RTLD_LOCAL) };
            if !lib.is_null() {
                break;
            }
            why = dl_error();
        }
        if lib.is_null() {
            return Err(format!(
                "cannot load OpenNI2 ({why}): install Debian's libopenni2-0 (or libopenni2-dev)"
            ));
        }
        macro_rules! sym {
            ($name:literal) => {{
                let c = CString::new($name).expect("a name without NUL");
                // SAFETY: dlsym on a handle dlopen returned.
                let p = unsafe { libc::dlsym(lib, c.as_ptr()) };
                if p.is_null() {
                    return Err(format!(
                        "the OpenNI2 library has no `{}` ({}): an OpenNI 2.2 library is needed",
                        $name,
                        dl_error()
                    ));
                }
                // SAFETY: the symbol is the C function OniCAPI.h declares
                // with this signature.
                unsafe { as_fn(p) }
            }};
        }
        Ok(Api {
            initialize: sym!("oniInitialize"),
            shutdown: sym!("oniShutdown"),
            get_extended_error: sym!("oniGetExtendedError"),
            device_open: sym!("oniDeviceOpen"),
            device_close: sym!("oniDeviceClose"),
            device_get_info: sym!("oniDeviceGetInfo"),
            device_create_stream: sym!("oniDeviceCreateStream"),
            device_set_property: sym!("oniDeviceSetProperty"),
            device_get_property: sym!("oniDeviceGetProperty"),
            device_is_property_supported: sym!("oniDeviceIsPropertySupported"),
            device_is_image_registration_mode_supported: sym!(
                "oniDeviceIsImageRegistrationModeSupported"
            ),
            device_enable_depth_color_sync: sym!("oniDeviceEnableDepthColorSync"),
            stream_destroy: sym!("oniStreamDestroy"),
            stream_start: sym!("oniStreamStart"),
            stream_stop: sym!("oniStreamStop"),
            stream_read_frame: sym!("oniStreamReadFrame"),
            stream_set_property: sym!("oniStreamSetProperty"),
            stream_get_property: sym!("oniStreamGetProperty"),
            frame_release: sym!("oniFrameRelease"),
            wait_for_any_stream: sym!("oniWaitForAnyStream"),
        })
    }

    /// OpenNI2's last error text.
    pub fn last_error(&self) -> String {
        // SAFETY: oniGetExtendedError returns a NUL-terminated string
        // owned by the library (or null).
        let p = unsafe { (self.get_extended_error)() };
        if p.is_null() {
            return String::new();
        }
        // SAFETY: non-null and NUL-terminated, as above.
        unsafe { CStr::from_ptr(p) }
            .to_string_lossy()
            .trim()
            .to_string()
    }
}

/// A symbol's address as the function pointer type `F`.
///
/// # Safety
/// `F` must be the C function type of the symbol at `p`.
unsafe fn as_fn<F: Copy>(p: *mut c_void) -> F {
    assert_eq!(
        std::mem::size_of::<F>(),
        std::mem::size_of::<*mut c_void>(),
        "a function pointer"
    );
    // SAFETY: the sizes agree, and the caller vouches for the type.
    unsafe { std::mem::transmute_copy::<*mut c_void, F>(&p) }
}

/// dlerror's text.
fn dl_error() -> String {
    // SAFETY: dlerror returns a NUL-terminated string or null.
    let p = unsafe { libc::dlerror() };
    if p.is_null() {
        return "no reason given".into();
    }
    // SAFETY: non-null and NUL-terminated.
    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
}

/// A fixed-size C string field as text.
pub fn field(chars: &[c_char]) -> String {
    let bytes: Vec<u8> = chars
        .iter()
        .take_while(|&&c| c != 0)
        .map(|&c| c as u8)
        .collect();
    String::from_utf8_lossy(&bytes).into_owned()
}
