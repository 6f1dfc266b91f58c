// GenICam cameras and 3-D line profilers through Aravis 0.8 (GigE Vision and USB3 Vision): open by
// address or name, set the pixel format, region, frame rate, exposure, gain, trigger and the GigE
// packet size through ArvCamera (which maps the older feature names, ExposureTimeAbs and GainRaw),
// stream into a fixed pool of buffers handed to Aravis at open (arv_buffer_new_full over this
// object's memory), and hand each frame on with its device timestamp and frame id.
//
// Memory: the pool is allocated once in open(); next() pops a filled buffer, calls the frame
// function and pushes the buffer back, allocating nothing. Aravis's own stream thread allocates
// per frame internally (its packet bookkeeping); that is outside seamstream's per-frame path.
//
// Losses: a buffer whose status is not ARV_BUFFER_STATUS_SUCCESS (missing packets, timeout, size
// mismatch) is counted incomplete and dropped, or passed on flagged with pass_incomplete; frame ids
// that jump (16-bit GigE Vision ids 1..65535, 0 never used, the wrap handled; 64-bit ids where the
// device sends them) count the frames between as lost; missing and resent packets come from the
// stream's own statistics. A camera that stops answering (GigE Vision control lost, a USB3 Vision
// device unplugged) ends the stream with a message, never a hang.
//
// Every feature the camera lacks or refuses is said in setup().notes by its GenICam name.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace seamstream::drivers {

enum class GenicamTransport : std::uint8_t { kAny = 0, kGigE, kU3V };

struct GenicamConfig {
  GenicamTransport transport = GenicamTransport::kAny;
  std::string device;        ///< an address (GigE: 127.0.0.1), a device id or serial; "" the first found
  std::string pixel_format;  ///< GenICam name (Mono8, Mono10, Mono12, Mono16, Coord3D_C16, Coord3D_ABC32f); "" the camera's
  std::uint32_t x = 0, y = 0, width = 0, height = 0;  ///< region; width/height 0: the camera's
  double fps = 0.0;           ///< AcquisitionFrameRate; 0: the camera's
  double exposure_us = -1.0;  ///< ExposureTime (ExposureTimeAbs); < 0: the camera's
  double gain = -1.0;         ///< Gain (GainRaw); < 0: the camera's
  std::string trigger;        ///< "": leave; "off": TriggerMode Off; else TriggerMode On, TriggerSource this (Line0, Software, ...)
  std::uint32_t packet_size = 0;  ///< GevSCPSPacketSize; 0: the largest the path accepts (arv_camera_gv_auto_packet_size)
  int resend = -1;                ///< GigE packet resend requests: 1 on, 0 off, -1 Aravis's default (on)
  std::uint32_t buffers = 16;     ///< the fixed pool
  bool pass_incomplete = false;   ///< hand on buffers with missing packets (flagged) instead of dropping them
};

/// The scale and offset of one 3-D coordinate (SFNC Scan3dCoordinateSelector = A, B or C).
struct Scan3dAxis {
  bool present = false;  ///< the camera has Scan3dCoordinateScale for this coordinate
  double scale = 1.0, offset = 0.0;
};

/// What open() set up, and what it could not (notes, one line each, the feature named).
struct GenicamSetup {
  std::string vendor, model, serial, device_id, transport;  ///< transport: "gige" or "u3v"
  std::string pixel_format;       ///< the GenICam name of the format streaming
  std::uint32_t pixel_format_value = 0;
  std::uint32_t x = 0, y = 0, width = 0, height = 0;
  std::uint32_t sensor_width = 0, sensor_height = 0;
  std::uint32_t payload = 0, packet_size = 0;
  double fps = 0.0, exposure_us = 0.0, gain = 0.0;
  Scan3dAxis a, b, c;             ///< Scan3d scale/offset per coordinate (3-D formats)
  bool has_invalid = false;       ///< Scan3dInvalidDataFlag / a Scan3dInvalidDataValue feature
  double invalid_value = 0.0;
  std::vector<std::string> notes;
};

struct GenicamStats {
  std::uint64_t frames = 0;               ///< complete frames handed on
  std::uint64_t frames_incomplete = 0;    ///< buffers with status != SUCCESS (dropped unless passed)
  std::uint64_t frames_incomplete_passed = 0;
  std::uint64_t frames_lost = 0;          ///< frame ids skipped
  std::uint64_t frames_at_stop = 0;       ///< complete frames in flight when stop() ran (not handed on)
  /// Packets that never came: every accounted frame's packets (leader, data, trailer) less those
  /// received (GigE Vision; a frame lost whole counts all of its packets).
  std::uint64_t packets_missing = 0;
  std::uint64_t packets_after_gap = 0;    ///< Aravis's n_missing_packets: a frame's packets after its first gap
  std::uint64_t packets_resent = 0;       ///< the stream's n_resent_packets
  std::uint64_t packets_received = 0;     ///< the stream's n_received_packets
  std::uint64_t underruns = 0;            ///< the stream found no free buffer (the pool was short)
  std::uint64_t timeouts = 0;             ///< next() calls that saw no frame
  std::uint64_t first_ns = 0, last_ns = 0;  ///< host reception times of the first and last frame handed on
};

/// A delivered frame: its bytes (valid during the call), size, format and device ids.
struct GenicamFrame {
  const std::uint8_t* data = nullptr;
  std::size_t bytes = 0;           ///< the image's bytes (no chunk trailer)
  const std::uint8_t* raw = nullptr;  ///< the whole buffer, chunks included
  std::size_t raw_bytes = 0;
  std::uint32_t width = 0, height = 0, pixel_format = 0;
  std::uint32_t x = 0, y = 0;
  std::uint64_t frame_id = 0;      ///< as sent (GigE Vision: 1..65535)
  std::uint64_t frame_index = 0;   ///< frames since the first, lost ones included (the wrap unwound)
  std::uint64_t timestamp_ns = 0;  ///< the device's timestamp
  std::uint64_t system_ns = 0;     ///< the host's reception time
  bool incomplete = false;
  bool has_chunks = false;
};
using GenicamFrameFn = void (*)(void* ctx, const GenicamFrame& f);

/// Bits per pixel and the laser-line or 3-D role of a pixel format; false for one seamstream cannot use.
enum class GenicamKind : std::uint8_t { kUnusable = 0, kMono, kCoord3dC16, kCoord3dAbc32f };
GenicamKind genicam_kind(std::uint32_t pixel_format) noexcept;
/// The largest sample value of a Mono format (255, 1023, 4095, 65535); 0 for others.
std::uint32_t genicam_max_value(std::uint32_t pixel_format) noexcept;
constexpr std::uint32_t kPixelMono8 = 0x01080001, kPixelMono10 = 0x01100003, kPixelMono12 = 0x01100005,
                        kPixelMono16 = 0x01100007, kPixelCoord3dC16 = 0x011000B8, kPixelCoord3dAbc32f = 0x026000C0;

/// Frame-id bookkeeping: 16-bit GigE Vision ids (1..65535, 0 skipped by the sender) or 64-bit ones.
class FrameIdTracker {
 public:
  /// The frames lost since the last id (0 for the first); *index the frame's index since the first.
  std::uint64_t next(std::uint64_t id, bool sixteen_bit, std::uint64_t* index) noexcept;

 private:
  bool started_ = false, have_last_ = false;
  std::uint64_t last_ = 0, index_ = 0;
};

class GenicamSource {
 public:
  /// Opens, sets the features, allocates the pool and starts acquisition. Null with *err set
  /// (no device: the transport and the address named; a pixel format seamstream cannot use: named).
  static std::unique_ptr<GenicamSource> open(const GenicamConfig& cfg, std::string* err);
  ~GenicamSource();
  GenicamSource(const GenicamSource&) = delete;
  GenicamSource& operator=(const GenicamSource&) = delete;
  /// Waits up to timeout_ms for the next frame and hands it to fn. 1: a frame; 0: none (timeout, an
  /// incomplete buffer dropped); -1: the stream ended (*err says why).
  int next(int timeout_ms, GenicamFrameFn fn, void* ctx, std::string* err);
  /// Stops acquisition and counts the frames still in flight (call before the final stats()).
  void stop();
  /// The counters, the stream's packet statistics read now.
  GenicamStats stats();
  const GenicamSetup& setup() const { return setup_; }
  /// The pool's bytes (fixed at open).
  std::size_t pool_bytes() const { return pool_.size(); }

  struct Impl;

 private:
  GenicamSource() = default;
  bool account(void* buffer, GenicamFrame* f);
  std::unique_ptr<Impl> impl_;
  std::vector<std::uint8_t> pool_;
  GenicamSetup setup_;
  GenicamStats st_{};
  FrameIdTracker ids_;
  bool pass_ = false;
  std::uint64_t accounted_ = 0;  // buffers popped (delivered, dropped, at stop)
};

struct GenicamDeviceInfo {
  std::string id, vendor, model, serial, transport, address, physical_id;
};
/// Every device Aravis finds on every interface (GigE Vision discovery, USB3 Vision enumeration).
std::vector<GenicamDeviceInfo> genicam_list();

}  // namespace seamstream::drivers
