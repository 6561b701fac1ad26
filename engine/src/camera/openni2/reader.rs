//! The OpenNI2 reader: a process of its own (`skyshow openni2-reader`)
//! that opens a device or a `.oni` file through OpenNI2 and sends colour
//! and depth frame pairs down a pipe (`super::protocol`).
//!
//! OpenNI2 and its drivers are C and C++ libraries; a damaged recording
//! can make them crash (a byte flipped in a `.oni` file crashed the file
//! driver in one of nine tries here). Running them in this process keeps a
//! crash away from the figure's loop: skyshow sees the pipe close, says
//! why, and the e-stop or the outage takes it from there.
//!
//! - **A file** plays through OpenNI2's own file driver, in its recorded
//!   modes (they cannot be set), one frame pair per request: the driver's
//!   playback speed is set to "as fast as read" and repeat off, so skyshow
//!   paces it (the recorded pace in real time, lockstep with `--fast`).
//! - **A device** is asked for `width`x`height` at 30 Hz, depth in
//!   millimetres, RGB888 colour, registered depth and synchronised
//!   streams, and streams without requests.
//!
//! Colour and depth are paired by their timestamps, within half a frame
//! period; a frame with no partner is dropped and counted. Depth leaves in
//! millimetres, colour as BGR. Library output goes to standard error (the
//! command line points standard output at standard error before calling
//! [`serve`]), so it cannot corrupt the pipe.

use std::ffi::{CString, c_int, c_void};
use std::io::{Read, Write};

use super::ffi::{self, Api, DeviceHandle, StreamHandle};
use super::protocol::{self, FramePair, Info, Mode, Msg};

/// What to open.
#[derive(Debug, Clone, PartialEq)]
pub struct ReaderConfig {
    /// A device URI or a `.oni` path; None: the first device found.
    pub uri: Option<String>,
    /// A live device's size.
    pub width: u32,
    pub height: u32,
}

/// One stream's frame, converted.
struct Converted {
    timestamp_us: u64,
    index: u32,
    /// BGR for colour, millimetres for depth.
    color: Vec<u8>,
    depth: Vec<u16>,
}

/// An open device and its two streams.
struct Session<'a> {
    api: &'a Api,
    device: DeviceHandle,
    depth: StreamHandle,
    color: StreamHandle,
    depth_mode: Mode,
    color_mode: Mode,
}

/// Serves frames until the request pipe closes, a quit request comes, or
/// the file ends; the process's exit code.
pub fn serve(config: &ReaderConfig, mut out: impl Write, mut input: impl Read) -> i32 {
    let api = match Api::load() {
        Ok(a) => a,
        Err(e) => return fail(&mut out, e),
    };
    match run(&api, config, &mut out, &mut input) {
        Ok(()) => 0,
        Err(e) => fail(&mut out, e),
    }
}

fn fail(out: &mut impl Write, why: String) -> i32 {
    let _ = protocol::write(out, &Msg::Error(why));
    1
}

fn run(
    api: &Api,
    config: &ReaderConfig,
    out: &mut impl Write,
    input: &mut impl Read,
) -> Result<(), String> {
    // SAFETY: the C API's documented calls, with valid out-pointers; the
    // handles live until the process ends.
    let status = unsafe { (api.initialize)(ffi::API_VERSION) };
    if status != ffi::STATUS_OK {
        return Err(format!("cannot start OpenNI2: {}", api.last_error()));
    }
    let uri = config
        .uri
        .as_deref()
        .map(|u| CString::new(u).map_err(|_| "the URI has a NUL byte".to_string()))
        .transpose()?;
    let mut device: DeviceHandle = std::ptr::null_mut();
    // SAFETY: a valid C string or null (the first device), a valid out-pointer.
    let status = unsafe {
        (api.device_open)(
            uri.as_ref().map_or(std::ptr::null(), |u| u.as_ptr()),
            &mut device,
        )
    };
    if status != ffi::STATUS_OK || device.is_null() {
        return Err(match &config.uri {
            Some(u) => format!(
                "OpenNI2 cannot open `{}`: {} (a .oni file that is damaged or not a recording, or a device that is not plugged in)",
                crate::diag::quote(u),
                or_no_reason(api.last_error())
            ),
            None => format!(
                "no camera could be opened (is it plugged in, and is its driver installed?): {}",
                or_no_reason(api.last_error())
            ),
        });
    }
    // SAFETY: an open device; the property id is OniCProperties.h's.
    let file =
        unsafe { (api.device_is_property_supported)(device, ffi::DEVICE_PROPERTY_PLAYBACK_SPEED) }
            != 0;
    let mut info_raw = std::mem::MaybeUninit::<ffi::DeviceInfo>::zeroed();
    // SAFETY: an open device and a zeroed struct of the right layout.
    let info_raw = unsafe {
        (api.device_get_info)(device, info_raw.as_mut_ptr());
        info_raw.assume_init()
    };
    let mut s = Session {
        api,
        device,
        depth: create_stream(api, device, ffi::SENSOR_DEPTH, "depth")?,
        color: create_stream(api, device, ffi::SENSOR_COLOR, "colour")?,
        depth_mode: Mode {
            width: 0,
            height: 0,
            fps: 0,
            format: 0,
        },
        color_mode: Mode {
            width: 0,
            height: 0,
            fps: 0,
            format: 0,
        },
    };
    let registration = if file {
        s.set_device_property(ffi::DEVICE_PROPERTY_PLAYBACK_SPEED, -1.0f32)?;
        s.set_device_property(ffi::DEVICE_PROPERTY_PLAYBACK_REPEAT_ENABLED, 0 as c_int)?;
        match s.device_property::<c_int>(ffi::DEVICE_PROPERTY_IMAGE_REGISTRATION) {
            Some(ffi::IMAGE_REGISTRATION_DEPTH_TO_COLOR) => "depth_to_color",
            Some(_) => "off",
            None => "unsupported",
        }
    } else {
        for (stream, format, what) in [
            (s.depth, ffi::PIXEL_DEPTH_1_MM, "depth in millimetres"),
            (s.color, ffi::PIXEL_RGB888, "RGB888 colour"),
        ] {
            let mode = ffi::VideoMode {
                pixel_format: format,
                resolution_x: config.width as c_int,
                resolution_y: config.height as c_int,
                fps: 30,
            };
            s.set_stream_property(stream, ffi::STREAM_PROPERTY_VIDEO_MODE, mode)
                .map_err(|e| {
                    format!(
                        "the camera has no {}x{} 30 Hz mode with {what}: {e}",
                        config.width, config.height
                    )
                })?;
        }
        // SAFETY: an open device.
        let registers = unsafe {
            (api.device_is_image_registration_mode_supported)(
                device,
                ffi::IMAGE_REGISTRATION_DEPTH_TO_COLOR,
            )
        } != 0;
        // SAFETY: an open device.
        unsafe { (api.device_enable_depth_color_sync)(device) };
        if registers
            && s.set_device_property(
                ffi::DEVICE_PROPERTY_IMAGE_REGISTRATION,
                ffi::IMAGE_REGISTRATION_DEPTH_TO_COLOR,
            )
            .is_ok()
        {
            "depth_to_color"
        } else {
            "off"
        }
    };
    s.depth_mode = s.mode(s.depth, "depth")?;
    s.color_mode = s.mode(s.color, "colour")?;
    check_formats(&s.depth_mode, &s.color_mode)?;
    let frames = if file {
        let d = s.stream_property::<c_int>(s.depth, ffi::STREAM_PROPERTY_NUMBER_OF_FRAMES);
        let c = s.stream_property::<c_int>(s.color, ffi::STREAM_PROPERTY_NUMBER_OF_FRAMES);
        d.zip(c).map(|(d, c)| d.min(c).max(0) as u32)
    } else {
        None
    };
    let fov = |p| {
        s.stream_property::<f32>(s.depth, p)
            .map_or(0.0, f64::from)
            .max(0.0)
    };
    let info = Info {
        vendor: ffi::field(&info_raw.vendor),
        name: ffi::field(&info_raw.name),
        uri: ffi::field(&info_raw.uri),
        file,
        frames,
        depth: s.depth_mode,
        color: s.color_mode,
        registration: registration.to_string(),
        depth_hfov_rad: fov(ffi::STREAM_PROPERTY_HORIZONTAL_FOV),
        depth_vfov_rad: fov(ffi::STREAM_PROPERTY_VERTICAL_FOV),
    };
    for (stream, what) in [(s.depth, "depth"), (s.color, "colour")] {
        // SAFETY: a stream created on the open device.
        if unsafe { (api.stream_start)(stream) } != ffi::STATUS_OK {
            return Err(format!(
                "the {what} stream would not start: {}",
                or_no_reason(api.last_error())
            ));
        }
    }
    protocol::write(out, &Msg::Info(info)).map_err(|e| e.to_string())?;
    let fps = s.depth_mode.fps.max(1);
    let half_period_us = 500_000 / u64::from(fps);
    let mut pairing = Pairing {
        frames,
        ..Pairing::default()
    };
    if file {
        let mut byte = [0u8; 1];
        loop {
            match input.read(&mut byte) {
                Ok(1) if byte[0] == protocol::REQUEST_NEXT => {}
                _ => return Ok(()),
            }
            match s.next_pair(&mut pairing, half_period_us, 2000)? {
                Some(p) => protocol::write(out, &Msg::Frame(p)),
                None => {
                    protocol::write(out, &Msg::End).map_err(|e| e.to_string())?;
                    return Ok(());
                }
            }
            .map_err(|e| e.to_string())?;
        }
    }
    let mut silent_ms = 0u64;
    loop {
        match s.next_pair(&mut pairing, half_period_us, 100)? {
            Some(p) => {
                silent_ms = 0;
                protocol::write(out, &Msg::Frame(p)).map_err(|e| e.to_string())?;
            }
            None => {
                silent_ms += 100;
                if silent_ms == 2000 {
                    protocol::write(
                        out,
                        &Msg::Note("the camera has sent nothing for 2 s (unplugged, or its USB link lost?); waiting for it".into()),
                    )
                    .map_err(|e| e.to_string())?;
                }
            }
        }
    }
}

fn or_no_reason(text: String) -> String {
    if text.is_empty() {
        "OpenNI2 gives no reason".into()
    } else {
        text
    }
}

fn create_stream(
    api: &Api,
    device: DeviceHandle,
    sensor: c_int,
    what: &str,
) -> Result<StreamHandle, String> {
    let mut stream: StreamHandle = std::ptr::null_mut();
    // SAFETY: an open device and a valid out-pointer.
    let status = unsafe { (api.device_create_stream)(device, sensor, &mut stream) };
    if status != ffi::STATUS_OK || stream.is_null() {
        return Err(format!(
            "no {what} stream: {}",
            or_no_reason(api.last_error())
        ));
    }
    Ok(stream)
}

/// Formats this reader converts.
fn check_formats(depth: &Mode, color: &Mode) -> Result<(), String> {
    if ![ffi::PIXEL_DEPTH_1_MM, ffi::PIXEL_DEPTH_100_UM].contains(&depth.format) {
        return Err(format!(
            "the depth stream's pixel format {} is not depth in millimetres or 100 micrometres",
            depth.format
        ));
    }
    if ![
        ffi::PIXEL_RGB888,
        ffi::PIXEL_YUV422,
        ffi::PIXEL_YUYV,
        ffi::PIXEL_GRAY8,
    ]
    .contains(&color.format)
    {
        return Err(format!(
            "the colour stream's pixel format {} is not RGB888, YUV422, YUYV or GRAY8",
            color.format
        ));
    }
    for (m, what) in [(depth, "depth"), (color, "colour")] {
        if !(1..=protocol::MAX_SIDE_PX).contains(&m.width)
            || !(1..=protocol::MAX_SIDE_PX).contains(&m.height)
        {
            return Err(format!(
                "the {what} stream is {}x{} pixels",
                m.width, m.height
            ));
        }
    }
    Ok(())
}

/// The frames read and not yet paired.
#[derive(Default)]
struct Pairing {
    depth: Option<Converted>,
    color: Option<Converted>,
    unpaired: u32,
    /// Frames read of each stream, and how many a file has.
    depth_read: u32,
    color_read: u32,
    frames: Option<u32>,
}

impl Session<'_> {
    fn set_device_property<T: Copy>(&self, id: c_int, value: T) -> Result<(), String> {
        // SAFETY: an open device; `value` is the type OniCProperties.h
        // gives the property.
        let status = unsafe {
            (self.api.device_set_property)(
                self.device,
                id,
                (&value as *const T).cast::<c_void>(),
                std::mem::size_of::<T>() as c_int,
            )
        };
        if status == ffi::STATUS_OK {
            Ok(())
        } else {
            Err(or_no_reason(self.api.last_error()))
        }
    }

    fn device_property<T: Copy + Default>(&self, id: c_int) -> Option<T> {
        let mut value = T::default();
        let mut size = std::mem::size_of::<T>() as c_int;
        // SAFETY: as above, with a buffer of the property's size.
        let status = unsafe {
            (self.api.device_get_property)(
                self.device,
                id,
                (&mut value as *mut T).cast::<c_void>(),
                &mut size,
            )
        };
        (status == ffi::STATUS_OK).then_some(value)
    }

    fn set_stream_property<T: Copy>(
        &self,
        stream: StreamHandle,
        id: c_int,
        value: T,
    ) -> Result<(), String> {
        // SAFETY: a stream of the open device; `value` is the property's type.
        let status = unsafe {
            (self.api.stream_set_property)(
                stream,
                id,
                (&value as *const T).cast::<c_void>(),
                std::mem::size_of::<T>() as c_int,
            )
        };
        if status == ffi::STATUS_OK {
            Ok(())
        } else {
            Err(or_no_reason(self.api.last_error()))
        }
    }

    fn stream_property<T: Copy + Default>(&self, stream: StreamHandle, id: c_int) -> Option<T> {
        let mut value = T::default();
        let mut size = std::mem::size_of::<T>() as c_int;
        // SAFETY: as above.
        let status = unsafe {
            (self.api.stream_get_property)(
                stream,
                id,
                (&mut value as *mut T).cast::<c_void>(),
                &mut size,
            )
        };
        (status == ffi::STATUS_OK).then_some(value)
    }

    fn mode(&self, stream: StreamHandle, what: &str) -> Result<Mode, String> {
        let m: ffi::VideoMode = self
            .stream_property(stream, ffi::STREAM_PROPERTY_VIDEO_MODE)
            .ok_or_else(|| format!("the {what} stream has no video mode"))?;
        Ok(Mode {
            width: m.resolution_x.max(0) as u32,
            height: m.resolution_y.max(0) as u32,
            fps: m.fps.max(0) as u32,
            format: m.pixel_format,
        })
    }

    /// The next colour and depth pair, reading frames as they come and
    /// pairing them by time; None when no frame came within `wait_ms`
    /// (the end of a file, or a silent device).
    fn next_pair(
        &self,
        pairing: &mut Pairing,
        half_period_us: u64,
        wait_ms: c_int,
    ) -> Result<Option<FramePair>, String> {
        loop {
            if let (Some(d), Some(c)) = (&pairing.depth, &pairing.color) {
                if d.timestamp_us.abs_diff(c.timestamp_us) <= half_period_us {
                    let (d, c) = (
                        pairing.depth.take().expect("a depth frame"),
                        pairing.color.take().expect("a colour frame"),
                    );
                    let unpaired = std::mem::take(&mut pairing.unpaired);
                    return Ok(Some(FramePair {
                        width: self.depth_mode.width,
                        height: self.depth_mode.height,
                        depth_us: d.timestamp_us,
                        color_us: c.timestamp_us,
                        index: d.index,
                        unpaired,
                        color_bgr: c.color,
                        depth_mm: d.depth,
                    }));
                }
                // The older one has no partner: drop it.
                if d.timestamp_us < c.timestamp_us {
                    pairing.depth = None;
                } else {
                    pairing.color = None;
                }
                pairing.unpaired += 1;
            }
            // A file's streams both read to their ends: nothing more comes.
            if pairing
                .frames
                .is_some_and(|n| pairing.depth_read >= n && pairing.color_read >= n)
            {
                return Ok(None);
            }
            let mut streams = [self.depth, self.color];
            let mut which: c_int = -1;
            // SAFETY: two streams of the open device, a valid index pointer.
            let status = unsafe {
                (self.api.wait_for_any_stream)(streams.as_mut_ptr(), 2, &mut which, wait_ms)
            };
            if status == ffi::STATUS_TIME_OUT {
                return Ok(None);
            }
            if status != ffi::STATUS_OK || !(0..=1).contains(&which) {
                return Err(format!(
                    "waiting for frames failed: {}",
                    or_no_reason(self.api.last_error())
                ));
            }
            let (stream, depth) = if which == 0 {
                (self.depth, true)
            } else {
                (self.color, false)
            };
            let converted = self.read(stream, depth)?;
            if depth {
                pairing.depth_read += 1;
            } else {
                pairing.color_read += 1;
            }
            let slot = if depth {
                &mut pairing.depth
            } else {
                &mut pairing.color
            };
            match converted {
                Some(c) => {
                    if slot.replace(c).is_some() {
                        pairing.unpaired += 1;
                    }
                }
                None => pairing.unpaired += 1,
            }
        }
    }

    /// Reads one frame of `stream` and converts it; None for a frame that
    /// does not fit its mode (counted as unpaired by the caller's
    /// replacement, said by nothing else).
    fn read(&self, stream: StreamHandle, depth: bool) -> Result<Option<Converted>, String> {
        let mut frame: *mut ffi::Frame = std::ptr::null_mut();
        // SAFETY: a started stream of the open device, a valid out-pointer.
        let status = unsafe { (self.api.stream_read_frame)(stream, &mut frame) };
        if status != ffi::STATUS_OK || frame.is_null() {
            return Err(format!(
                "reading a frame failed: {}",
                or_no_reason(self.api.last_error())
            ));
        }
        // SAFETY: OpenNI2 gave a frame; it is released below, after the
        // copy, and its data is `data_size` bytes.
        let f = unsafe { &*frame };
        let mode = if depth {
            self.depth_mode
        } else {
            self.color_mode
        };
        let converted = if f.data.is_null()
            || f.width != mode.width as c_int
            || f.height != mode.height as c_int
            || f.data_size < 0
        {
            None
        } else {
            // SAFETY: `data` points to `data_size` bytes until release.
            let data =
                unsafe { std::slice::from_raw_parts(f.data.cast::<u8>(), f.data_size as usize) };
            convert(data, f, &mode, depth)
        };
        // SAFETY: the frame read above, released once.
        unsafe { (self.api.frame_release)(frame) };
        Ok(converted)
    }
}

/// A frame's bytes as BGR or millimetres; None if they do not fit.
fn convert(data: &[u8], f: &ffi::Frame, mode: &Mode, depth: bool) -> Option<Converted> {
    let (w, h) = (mode.width as usize, mode.height as usize);
    let bpp = match mode.format {
        ffi::PIXEL_DEPTH_1_MM | ffi::PIXEL_DEPTH_100_UM => 2,
        ffi::PIXEL_RGB888 => 3,
        ffi::PIXEL_YUV422 | ffi::PIXEL_YUYV => 2,
        ffi::PIXEL_GRAY8 => 1,
        _ => return None,
    };
    let stride = if f.stride > 0 {
        f.stride as usize
    } else {
        w * bpp
    };
    if stride < w * bpp || data.len() < stride * (h - 1) + w * bpp {
        return None;
    }
    let row = |y: usize| &data[y * stride..y * stride + w * bpp];
    let mut out = Converted {
        timestamp_us: f.timestamp,
        index: f.frame_index.max(0) as u32,
        color: Vec::new(),
        depth: Vec::new(),
    };
    if depth {
        out.depth.reserve(w * h);
        for y in 0..h {
            for p in row(y).chunks_exact(2) {
                let v = u16::from_le_bytes([p[0], p[1]]);
                out.depth.push(if mode.format == ffi::PIXEL_DEPTH_100_UM {
                    v / 10
                } else {
                    v
                });
            }
        }
        return Some(out);
    }
    out.color.reserve(w * h * 3);
    for y in 0..h {
        let r = row(y);
        match mode.format {
            ffi::PIXEL_RGB888 => {
                for p in r.chunks_exact(3) {
                    out.color.extend_from_slice(&[p[2], p[1], p[0]]);
                }
            }
            ffi::PIXEL_GRAY8 => {
                for &g in r {
                    out.color.extend_from_slice(&[g, g, g]);
                }
            }
            _ => {
                // Two pixels in four bytes: UYVY (YUV422) or YUYV.
                for q in r.chunks_exact(4) {
                    let (y1, u, y2, v) = if mode.format == ffi::PIXEL_YUV422 {
                        (q[1], q[0], q[3], q[2])
                    } else {
                        (q[0], q[1], q[2], q[3])
                    };
                    out.color.extend_from_slice(&yuv_to_bgr(y1, u, v));
                    out.color.extend_from_slice(&yuv_to_bgr(y2, u, v));
                }
            }
        }
    }
    (out.color.len() == w * h * 3).then_some(out)
}

/// One pixel from BT.601 YUV (studio range) to BGR.
fn yuv_to_bgr(y: u8, u: u8, v: u8) -> [u8; 3] {
    let c = (f32::from(y) - 16.0) * 1.164;
    let d = f32::from(u) - 128.0;
    let e = f32::from(v) - 128.0;
    let clamp = |x: f32| x.round().clamp(0.0, 255.0) as u8;
    [
        clamp(c + 2.018 * d),
        clamp(c - 0.391 * d - 0.813 * e),
        clamp(c + 1.596 * e),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yuv_grey_is_grey() {
        assert_eq!(yuv_to_bgr(16, 128, 128), [0, 0, 0]);
        assert_eq!(yuv_to_bgr(235, 128, 128), [255, 255, 255]);
    }
}
