// GenICam cameras through Aravis. See genicam_source.hpp.
#include "seamstream/drivers/genicam_source.hpp"

#include <arv.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace seamstream::drivers {

namespace {

struct PixelName {
  const char* name;
  std::uint32_t value;
};
constexpr PixelName kUsable[] = {{"Mono8", kPixelMono8},           {"Mono10", kPixelMono10},
                                 {"Mono12", kPixelMono12},         {"Mono16", kPixelMono16},
                                 {"Coord3D_C16", kPixelCoord3dC16}, {"Coord3D_ABC32f", kPixelCoord3dAbc32f}};
const char* kUsableList = "Mono8, Mono10, Mono12, Mono16 (laser-line frames), Coord3D_C16, Coord3D_ABC32f (3-D lines)";

// The GError's message, cleared; "" when there was none.
std::string take(GError** e) {
  if (*e == nullptr) return {};
  std::string m = (*e)->message != nullptr ? (*e)->message : "error";
  g_clear_error(e);
  return m;
}

bool is_ipv4(const std::string& s) {
  unsigned a, b, c, d;
  char tail;
  return std::sscanf(s.c_str(), "%u.%u.%u.%u%c", &a, &b, &c, &d, &tail) == 4 && a < 256 && b < 256 && c < 256 && d < 256;
}

const char* protocol_of(GenicamTransport t) { return t == GenicamTransport::kU3V ? "USB3Vision" : "GigEVision"; }
const char* scheme_of(GenicamTransport t) { return t == GenicamTransport::kU3V ? "u3v" : t == GenicamTransport::kGigE ? "gige" : "genicam"; }

// The device id Aravis opens for cfg: an IPv4 address as it is (GigE Vision), else the listed
// device of that transport whose id, serial, model or address is cfg.device (the first without one).
bool resolve(const GenicamConfig& cfg, std::string* id, std::string* err) {
  const std::string where = std::string(scheme_of(cfg.transport)) + ":" + cfg.device;
  if (cfg.transport != GenicamTransport::kU3V && is_ipv4(cfg.device)) return *id = cfg.device, true;
  arv_update_device_list();
  const unsigned n = arv_get_n_devices();
  unsigned of_transport = 0;
  for (unsigned i = 0; i < n; ++i) {
    const char* proto = arv_get_device_protocol(i);
    if (cfg.transport != GenicamTransport::kAny && (proto == nullptr || std::strcmp(proto, protocol_of(cfg.transport)) != 0))
      continue;
    ++of_transport;
    const char* cand[] = {arv_get_device_id(i), arv_get_device_serial_nbr(i), arv_get_device_model(i), arv_get_device_address(i),
                          arv_get_device_physical_id(i)};
    for (const char* c : cand)
      if (cfg.device.empty() || (c != nullptr && cfg.device == c)) return *id = arv_get_device_id(i), true;
  }
  const std::string kind = cfg.transport == GenicamTransport::kAny ? "GenICam" : protocol_of(cfg.transport);
  *err = where + ": no " + kind + " device " + (cfg.device.empty() ? "" : "named '" + cfg.device + "' ") + "found (Aravis lists " +
         std::to_string(of_transport) + " " + kind + " device" + (of_transport == 1 ? "" : "s") +
         "; `seamstream genicam-list` shows them" +
         (cfg.transport == GenicamTransport::kU3V ? "; a USB3 Vision camera needs read-write access to its USB device node)"
                                                  : ")");
  return false;
}

}  // namespace

GenicamKind genicam_kind(std::uint32_t pf) noexcept {
  switch (pf) {
    case kPixelMono8:
    case kPixelMono10:
    case kPixelMono12:
    case kPixelMono16: return GenicamKind::kMono;
    case kPixelCoord3dC16: return GenicamKind::kCoord3dC16;
    case kPixelCoord3dAbc32f: return GenicamKind::kCoord3dAbc32f;
    default: return GenicamKind::kUnusable;
  }
}

std::uint32_t genicam_max_value(std::uint32_t pf) noexcept {
  switch (pf) {
    case kPixelMono8: return 255;
    case kPixelMono10: return 1023;
    case kPixelMono12: return 4095;
    case kPixelMono16: return 65535;
    default: return 0;
  }
}

std::uint64_t FrameIdTracker::next(std::uint64_t id, bool sixteen_bit, std::uint64_t* index) noexcept {
  if (started_) ++index_;  // the next place, unless the id says otherwise below
  started_ = true;
  *index = index_;
  if (id == 0) {
    // No id: a buffer whose leader never came (Aravis leaves its id 0). It takes the next id's place.
    if (have_last_) last_ = sixteen_bit ? last_ % 65535 + 1 : last_ + 1;
    return 0;
  }
  std::uint64_t lost = 0;
  if (have_last_) {
    std::uint64_t step;
    if (sixteen_bit) step = ((id - 1) + 65535 - ((last_ - 1) % 65535)) % 65535;  // 1..65535 in a ring of 65535
    else step = id > last_ ? id - last_ : 0;  // 64-bit ids do not wrap
    if (step == 0) {  // the same id again (or a step back): a duplicate, not a loss, and no new place
      --index_;
      *index = index_;
      return 0;
    }
    lost = step - 1;
    index_ += lost;
    *index = index_;
  }
  have_last_ = true;
  last_ = id;
  return lost;
}

struct GenicamSource::Impl {
  ArvCamera* cam = nullptr;
  ArvStream* stream = nullptr;
  std::atomic<bool> control_lost{false};
  bool gige = false;
  // The stream's statistics, by the index Aravis gives them (-1: the stream has none of that name).
  int i_missing = -1, i_resent = -1, i_received = -1, i_underruns = -1, i_duplicated = -1, i_ignored = -1;
  bool stopped = false, lost = false;
  ~Impl() {
    if (cam != nullptr && stream != nullptr && !stopped && !lost) {
      GError* e = nullptr;
      arv_camera_stop_acquisition(cam, &e);
      g_clear_error(&e);
    }
    if (stream != nullptr) g_object_unref(stream);
    if (cam != nullptr) g_object_unref(cam);
  }
  // Silent for 2 s: is the camera still there? A register read (the bootstrap's first word; Aravis
  // retries it) answers, at most once every 2 s. A triggered camera waiting for its trigger answers.
  std::chrono::steady_clock::time_point last_frame = std::chrono::steady_clock::now(), last_probe = last_frame;
  bool answers() {
    const auto now = std::chrono::steady_clock::now();
    if (now - last_frame < std::chrono::seconds(2) || now - last_probe < std::chrono::seconds(2)) return true;
    last_probe = now;
    GError* e = nullptr;
    guint32 v = 0;
    const bool ok = arv_device_read_register(arv_camera_get_device(cam), 0, &v, &e) && e == nullptr;
    g_clear_error(&e);
    return ok;
  }
  std::uint64_t info(int i) const { return i < 0 ? 0 : arv_stream_get_info_uint64(stream, static_cast<guint>(i)); }
};

namespace {

using Impl = GenicamSource::Impl;
// IPv4 + UDP + GVSP headers of a standard-id packet: a packet's payload is the packet size less these.
constexpr std::uint32_t kGvspOverhead = 36;

void note(GenicamSetup& su, const std::string& s) { su.notes.push_back(s); }

// PixelFormat: the one asked for (one seamstream can use and the camera offers), else the camera's;
// false with *err naming it when seamstream cannot use it.
bool set_pixel_format(ArvCamera* cam, const GenicamConfig& cfg, GenicamSetup& su, std::string* err) {
  GError* e = nullptr;
  if (!cfg.pixel_format.empty()) {
    bool usable = false;
    for (const PixelName& p : kUsable) usable = usable || cfg.pixel_format == p.name;
    if (!usable) return *err = "PixelFormat " + cfg.pixel_format + ": seamstream cannot use it (it takes " + kUsableList + ")", false;
    if (!arv_camera_is_enumeration_entry_available(cam, "PixelFormat", cfg.pixel_format.c_str(), &e)) {
      std::string offers;
      guint n = 0;
      const char** names = arv_camera_dup_available_pixel_formats_as_strings(cam, &n, nullptr);
      for (guint i = 0; names != nullptr && i < n; ++i) offers += std::string(i ? ", " : "") + names[i];
      g_free(names);
      const std::string why = take(&e);
      return *err = "PixelFormat " + cfg.pixel_format + ": the camera does not offer it (it offers " + offers + ")" +
                    (why.empty() ? "" : ": " + why), false;
    }
    arv_camera_set_pixel_format_from_string(cam, cfg.pixel_format.c_str(), &e);
    if (e != nullptr) return *err = "PixelFormat " + cfg.pixel_format + ": the camera refused it: " + take(&e), false;
  }
  su.pixel_format_value = static_cast<std::uint32_t>(arv_camera_get_pixel_format(cam, &e));
  const char* name = arv_camera_get_pixel_format_as_string(cam, nullptr);
  su.pixel_format = name != nullptr ? name : "?";
  if (e != nullptr) return *err = "PixelFormat: cannot read it: " + take(&e), false;
  if (genicam_kind(su.pixel_format_value) == GenicamKind::kUnusable) {
    char hex[16];
    std::snprintf(hex, sizeof hex, "0x%08X", su.pixel_format_value);
    return *err = "PixelFormat " + su.pixel_format + " (" + hex + "): seamstream cannot use it (it takes " + kUsableList +
                  "; choose one with ?format=NAME)", false;
  }
  return true;
}

// Width, Height, OffsetX, OffsetY: a region beyond the sensor is clamped to it (said), one that
// starts beyond it refused.
bool set_region(ArvCamera* cam, const GenicamConfig& cfg, GenicamSetup& su, std::string* err) {
  GError* e = nullptr;
  gint sw = 0, sh = 0;
  arv_camera_get_sensor_size(cam, &sw, &sh, &e);
  if (e != nullptr) note(su, "SensorWidth/SensorHeight: " + take(&e));
  su.sensor_width = static_cast<std::uint32_t>(sw);
  su.sensor_height = static_cast<std::uint32_t>(sh);
  if (cfg.width != 0 || cfg.height != 0 || cfg.x != 0 || cfg.y != 0) {
    gint x = 0, y = 0, w = 0, h = 0;
    arv_camera_get_region(cam, &x, &y, &w, &h, nullptr);
    std::uint32_t rw = cfg.width != 0 ? cfg.width : static_cast<std::uint32_t>(w);
    std::uint32_t rh = cfg.height != 0 ? cfg.height : static_cast<std::uint32_t>(h);
    if (sw > 0 && sh > 0) {
      if (cfg.x >= su.sensor_width || cfg.y >= su.sensor_height)
        return *err = "OffsetX/OffsetY " + std::to_string(cfg.x) + "," + std::to_string(cfg.y) + ": beyond the " +
                      std::to_string(sw) + " x " + std::to_string(sh) + " sensor", false;
      if (cfg.x + rw > su.sensor_width || cfg.y + rh > su.sensor_height) {
        const std::uint32_t cw = std::min(rw, su.sensor_width - cfg.x), ch = std::min(rh, su.sensor_height - cfg.y);
        note(su, "Width/Height " + std::to_string(rw) + " x " + std::to_string(rh) + " at " + std::to_string(cfg.x) + "," +
                     std::to_string(cfg.y) + " reach beyond the " + std::to_string(sw) + " x " + std::to_string(sh) +
                     " sensor: clamped to " + std::to_string(cw) + " x " + std::to_string(ch));
        rw = cw;
        rh = ch;
      }
    }
    arv_camera_set_region(cam, static_cast<gint>(cfg.x), static_cast<gint>(cfg.y), static_cast<gint>(rw), static_cast<gint>(rh), &e);
    if (e != nullptr) note(su, "Width/Height/OffsetX/OffsetY: the camera refused the region: " + take(&e));
  }
  gint x = 0, y = 0, w = 0, h = 0;
  arv_camera_get_region(cam, &x, &y, &w, &h, &e);
  if (e != nullptr) return *err = "Width/Height: cannot read the region: " + take(&e), false;
  su.x = static_cast<std::uint32_t>(x);
  su.y = static_cast<std::uint32_t>(y);
  su.width = static_cast<std::uint32_t>(w);
  su.height = static_cast<std::uint32_t>(h);
  if (cfg.width != 0 && (su.x != cfg.x || su.y != cfg.y) )
    note(su, "OffsetX/OffsetY: asked " + std::to_string(cfg.x) + "," + std::to_string(cfg.y) + ", the camera has " +
                 std::to_string(x) + "," + std::to_string(y));
  return w > 0 && h > 0 ? true : (*err = "Width/Height: the camera reports an empty region", false);
}

// AcquisitionFrameRate, ExposureTime, Gain, TriggerMode/TriggerSource: what the camera lacks or
// refuses is a note (the stream runs at the camera's own).
void set_acquisition(ArvCamera* cam, const GenicamConfig& cfg, GenicamSetup& su) {
  GError* e = nullptr;
  if (cfg.fps > 0) {
    if (!arv_camera_is_frame_rate_available(cam, nullptr)) note(su, "AcquisitionFrameRate: the camera has no frame rate control");
    else {
      arv_camera_set_frame_rate(cam, cfg.fps, &e);
      if (e != nullptr) note(su, "AcquisitionFrameRate " + std::to_string(cfg.fps) + ": refused: " + take(&e));
    }
  }
  su.fps = arv_camera_get_frame_rate(cam, &e);
  g_clear_error(&e);
  if (cfg.fps > 0 && std::abs(su.fps - cfg.fps) > 1e-3 * cfg.fps)
    note(su, "AcquisitionFrameRate: asked " + std::to_string(cfg.fps) + ", the camera runs at " + std::to_string(su.fps));
  if (cfg.exposure_us >= 0) {
    if (!arv_camera_is_exposure_time_available(cam, nullptr)) note(su, "ExposureTime: the camera has no exposure control");
    else {
      arv_camera_set_exposure_time(cam, cfg.exposure_us, &e);
      if (e != nullptr) note(su, "ExposureTime " + std::to_string(cfg.exposure_us) + " us: refused: " + take(&e));
    }
  }
  su.exposure_us = arv_camera_get_exposure_time(cam, &e);
  g_clear_error(&e);
  if (cfg.gain >= 0) {
    if (!arv_camera_is_gain_available(cam, nullptr)) note(su, "Gain: the camera has no gain control");
    else {
      arv_camera_set_gain(cam, cfg.gain, &e);
      if (e != nullptr) note(su, "Gain " + std::to_string(cfg.gain) + ": refused: " + take(&e));
    }
  }
  su.gain = arv_camera_get_gain(cam, &e);
  g_clear_error(&e);
  if (cfg.trigger == "off") {
    arv_camera_set_string(cam, "TriggerSelector", "FrameStart", &e);
    g_clear_error(&e);  // a camera with one trigger may have no selector
    arv_camera_set_string(cam, "TriggerMode", "Off", &e);
    if (e != nullptr) note(su, "TriggerMode Off: " + take(&e));
  } else if (!cfg.trigger.empty()) {
    arv_camera_set_trigger(cam, cfg.trigger.c_str(), &e);
    if (e != nullptr) note(su, "TriggerMode On / TriggerSource " + cfg.trigger + ": refused: " + take(&e));
  }
}

// The Scan3d features of a 3-D profiler: scale and offset per coordinate, the invalid value.
void read_scan3d(ArvCamera* cam, GenicamSetup& su) {
  GError* e = nullptr;
  const bool selector = arv_camera_is_feature_available(cam, "Scan3dCoordinateSelector", nullptr);
  const char* names[3] = {"CoordinateA", "CoordinateB", "CoordinateC"};
  Scan3dAxis* axes[3] = {&su.a, &su.b, &su.c};
  for (int i = 0; i < 3; ++i) {
    if (selector) {
      arv_camera_set_string(cam, "Scan3dCoordinateSelector", names[i], &e);
      if (e != nullptr) {
        g_clear_error(&e);
        continue;
      }
    } else if (i != 2) {
      continue;  // without a selector the one scale is C's
    }
    const double scale = arv_camera_get_float(cam, "Scan3dCoordinateScale", &e);
    if (e != nullptr) {
      g_clear_error(&e);
      continue;
    }
    const double offset = arv_camera_get_float(cam, "Scan3dCoordinateOffset", &e);
    if (e != nullptr) {
      note(su, std::string("Scan3dCoordinateOffset (") + names[i] + "): " + take(&e) + "; taken as 0");
    }
    *axes[i] = Scan3dAxis{true, scale, e == nullptr ? offset : 0.0};
  }
  if (!su.c.present) note(su, "Scan3dCoordinateScale (CoordinateC): the camera has none: its raw values are taken as mm");
  bool flag = true;
  if (arv_camera_is_feature_available(cam, "Scan3dInvalidDataFlag", nullptr)) {
    flag = arv_camera_get_boolean(cam, "Scan3dInvalidDataFlag", &e);
    g_clear_error(&e);
  }
  if (flag && arv_camera_is_feature_available(cam, "Scan3dInvalidDataValue", nullptr)) {
    su.invalid_value = arv_camera_get_float(cam, "Scan3dInvalidDataValue", &e);
    su.has_invalid = e == nullptr;
    if (e != nullptr) note(su, "Scan3dInvalidDataValue: " + take(&e));
  } else if (flag) {
    note(su, "Scan3dInvalidDataValue: the camera has none: no point is taken as invalid");
  }
}

// A buffer back to the stream, its frame id cleared: Aravis sets the id from the frame's leader
// only, so a frame whose leader was lost would otherwise carry the buffer's previous id.
void requeue(ArvStream* s, ArvBuffer* b) {
  arv_buffer_set_frame_id(b, 0);
  arv_stream_push_buffer(s, b);
}

void on_control_lost(ArvDevice*, gpointer p) { static_cast<Impl*>(p)->control_lost = true; }

// GevSCPSPacketSize (GigE Vision): packet_size, or the largest the path to the camera carries.
void set_transport(Impl& im, const GenicamConfig& cfg, GenicamSetup& su) {
  GError* e = nullptr;
  if (!im.gige) {
    if (cfg.packet_size != 0) note(su, "GevSCPSPacketSize: packet_size is for GigE Vision cameras, ignored");
    return;
  }
  if (cfg.packet_size != 0) {
    arv_camera_gv_set_packet_size(im.cam, static_cast<gint>(cfg.packet_size), &e);
    if (e != nullptr) note(su, "GevSCPSPacketSize " + std::to_string(cfg.packet_size) + ": refused: " + take(&e));
  } else {
    (void)arv_camera_gv_auto_packet_size(im.cam, &e);
    if (e != nullptr) note(su, "GevSCPSPacketSize: the automatic packet size failed: " + take(&e));
  }
  su.packet_size = arv_camera_gv_get_packet_size(im.cam, &e);
  g_clear_error(&e);
}

bool start_stream(Impl& im, const GenicamConfig& cfg, std::vector<std::uint8_t>& pool, GenicamSetup& su, std::string* err) {
  GError* e = nullptr;
  su.payload = arv_camera_get_payload(im.cam, &e);
  if (e != nullptr || su.payload == 0) return *err = "PayloadSize: cannot read it: " + take(&e), false;
  im.stream = arv_camera_create_stream(im.cam, nullptr, nullptr, &e);
  if (im.stream == nullptr) return *err = "cannot create the stream: " + take(&e), false;
  if (im.gige && cfg.resend >= 0)
    g_object_set(im.stream, "packet-resend", cfg.resend ? ARV_GV_STREAM_PACKET_RESEND_ALWAYS : ARV_GV_STREAM_PACKET_RESEND_NEVER, nullptr);
  for (guint i = 0; i < arv_stream_get_n_infos(im.stream); ++i) {
    const char* n = arv_stream_get_info_name(im.stream, i);
    if (n == nullptr || arv_stream_get_info_type(im.stream, i) != G_TYPE_UINT64) continue;
    const int k = static_cast<int>(i);
    if (std::strcmp(n, "n_missing_packets") == 0) im.i_missing = k;
    if (std::strcmp(n, "n_resent_packets") == 0) im.i_resent = k;
    if (std::strcmp(n, "n_received_packets") == 0) im.i_received = k;
    if (std::strcmp(n, "n_underruns") == 0) im.i_underruns = k;
    if (std::strcmp(n, "n_duplicated_packets") == 0) im.i_duplicated = k;
    if (std::strcmp(n, "n_ignored_packets") == 0) im.i_ignored = k;
  }
  const std::size_t stride = (std::size_t{su.payload} + 63) & ~std::size_t{63};
  const std::uint32_t nb = std::max<std::uint32_t>(cfg.buffers, 2);
  pool.assign(stride * nb, 0);
  for (std::uint32_t i = 0; i < nb; ++i)
    arv_stream_push_buffer(im.stream, arv_buffer_new_full(su.payload, pool.data() + stride * i, pool.data() + stride * i, nullptr));
  arv_camera_set_acquisition_mode(im.cam, ARV_ACQUISITION_MODE_CONTINUOUS, &e);
  if (e != nullptr) note(su, "AcquisitionMode Continuous: " + take(&e));
  arv_camera_start_acquisition(im.cam, &e);
  if (e != nullptr) return *err = "AcquisitionStart: " + take(&e), false;
  return true;
}

}  // namespace

std::unique_ptr<GenicamSource> GenicamSource::open(const GenicamConfig& cfg, std::string* err) {
  std::string id, why;
  if (!resolve(cfg, &id, err)) return nullptr;
  const std::string where = std::string(scheme_of(cfg.transport)) + ":" + cfg.device + ": ";
  std::unique_ptr<GenicamSource> s(new GenicamSource());
  s->impl_ = std::make_unique<Impl>();
  Impl& im = *s->impl_;
  GenicamSetup& su = s->setup_;
  GError* e = nullptr;
  im.cam = arv_camera_new(id.c_str(), &e);
  if (im.cam == nullptr) return *err = where + "cannot open the camera: " + take(&e), nullptr;
  im.gige = arv_camera_is_gv_device(im.cam);
  su.transport = im.gige ? "gige" : arv_camera_is_uv_device(im.cam) ? "u3v" : "other";
  if ((cfg.transport == GenicamTransport::kGigE && !im.gige) || (cfg.transport == GenicamTransport::kU3V && su.transport != "u3v"))
    return *err = where + "the device is a " + su.transport + " device, not " + scheme_of(cfg.transport), nullptr;
  const auto str = [&](const char* v) { return std::string(v != nullptr ? v : "?"); };
  su.vendor = str(arv_camera_get_vendor_name(im.cam, nullptr));
  su.model = str(arv_camera_get_model_name(im.cam, nullptr));
  su.serial = str(arv_camera_get_device_serial_number(im.cam, nullptr));
  su.device_id = id;
  arv_camera_set_range_check_policy(im.cam, ARV_RANGE_CHECK_POLICY_ENABLE);
  g_signal_connect(arv_camera_get_device(im.cam), "control-lost", G_CALLBACK(on_control_lost), &im);
  if (!set_pixel_format(im.cam, cfg, su, &why) || !set_region(im.cam, cfg, su, &why)) return *err = where + why, nullptr;
  set_acquisition(im.cam, cfg, su);
  if (genicam_kind(su.pixel_format_value) == GenicamKind::kCoord3dC16 || genicam_kind(su.pixel_format_value) == GenicamKind::kCoord3dAbc32f)
    read_scan3d(im.cam, su);
  set_transport(im, cfg, su);
  if (!start_stream(im, cfg, s->pool_, su, &why)) return *err = where + why, nullptr;
  s->pass_ = cfg.pass_incomplete;
  return s;
}

GenicamSource::~GenicamSource() = default;

// Ids, incompleteness and the counters of one buffer; false when it is dropped (incomplete, not passed).
bool GenicamSource::account(void* buffer, GenicamFrame* f) {
  auto* b = static_cast<ArvBuffer*>(buffer);
  f->frame_id = arv_buffer_get_frame_id(b);
  f->incomplete = arv_buffer_get_status(b) != ARV_BUFFER_STATUS_SUCCESS;
  st_.frames_lost += ids_.next(f->frame_id, impl_->gige && f->frame_id <= 65535, &f->frame_index);
  ++accounted_;
  if (f->incomplete) ++st_.frames_incomplete;
  return !f->incomplete || pass_;
}

int GenicamSource::next(int timeout_ms, GenicamFrameFn fn, void* ctx, std::string* err) {
  Impl& im = *impl_;
  if (im.stopped) return *err = "stopped", -1;
  ArvBuffer* b = arv_stream_timeout_pop_buffer(im.stream, static_cast<guint64>(timeout_ms > 0 ? timeout_ms : 0) * 1000);
  if (b == nullptr) {
    ++st_.timeouts;
    if (im.control_lost || !im.answers()) {
      im.lost = true;  // no stop command to a camera that does not answer (each would wait out its retries)
      *err = "the camera stopped answering (GenICam control lost: unplugged, powered off or its link down)";
      return -1;
    }
    return 0;
  }
  im.last_frame = std::chrono::steady_clock::now();
  GenicamFrame f;
  if (!account(b, &f)) {
    requeue(im.stream, b);
    return 0;
  }
  if (f.incomplete) ++st_.frames_incomplete_passed;
  else ++st_.frames;
  size_t n = 0;
  f.raw = static_cast<const std::uint8_t*>(arv_buffer_get_data(b, &n));
  f.raw_bytes = n;
  f.has_chunks = arv_buffer_has_chunks(b);
  if (!f.incomplete && (arv_buffer_get_payload_type(b) == ARV_BUFFER_PAYLOAD_TYPE_IMAGE || f.has_chunks)) {
    size_t m = 0;
    f.data = static_cast<const std::uint8_t*>(arv_buffer_get_image_data(b, &m));
    f.bytes = m;
  }
  f.width = static_cast<std::uint32_t>(std::max(0, arv_buffer_get_image_width(b)));
  f.height = static_cast<std::uint32_t>(std::max(0, arv_buffer_get_image_height(b)));
  f.x = static_cast<std::uint32_t>(std::max(0, arv_buffer_get_image_x(b)));
  f.y = static_cast<std::uint32_t>(std::max(0, arv_buffer_get_image_y(b)));
  f.pixel_format = static_cast<std::uint32_t>(arv_buffer_get_image_pixel_format(b));
  if (f.data == nullptr || f.incomplete) {
    // Incomplete: the whole buffer of our pool as it stands (the missing packets' bytes are stale),
    // with the region streaming when the leader was lost.
    f.raw = f.data = static_cast<const std::uint8_t*>(arv_buffer_get_user_data(b));
    f.raw_bytes = f.bytes = setup_.payload;
    if (f.width == 0 || f.height == 0 || f.pixel_format == 0) {
      f.width = setup_.width;
      f.height = setup_.height;
      f.x = setup_.x;
      f.y = setup_.y;
      f.pixel_format = setup_.pixel_format_value;
    }
  }
  f.timestamp_ns = arv_buffer_get_timestamp(b);
  f.system_ns = arv_buffer_get_system_timestamp(b);
  if (st_.first_ns == 0) st_.first_ns = f.system_ns;
  st_.last_ns = f.system_ns;
  fn(ctx, f);
  requeue(im.stream, b);
  return 1;
}

void GenicamSource::stop() {
  Impl& im = *impl_;
  if (im.stopped) return;
  im.stopped = true;
  if (!im.lost) {
    GError* e = nullptr;
    arv_camera_stop_acquisition(im.cam, &e);
    g_clear_error(&e);
  }
  // The frames in flight close within the stream's frame retention (100 ms by default): counted,
  // not handed on. At most 1 s: a camera that did not stop is not waited for.
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  while (std::chrono::steady_clock::now() < until) {
    ArvBuffer* b = arv_stream_timeout_pop_buffer(im.stream, 300000);
    if (b == nullptr) break;
    GenicamFrame f;
    if (account(b, &f) && !f.incomplete) ++st_.frames_at_stop;
    requeue(im.stream, b);
  }
}

GenicamStats GenicamSource::stats() {
  GenicamStats s = st_;
  const Impl& im = *impl_;
  s.packets_after_gap = im.info(im.i_missing);
  s.packets_resent = im.info(im.i_resent);
  s.packets_received = im.info(im.i_received);
  s.underruns = im.info(im.i_underruns);
  if (im.gige && setup_.packet_size > kGvspOverhead) {
    // Every frame the ids account for (delivered, incomplete, lost, closed at stop) has this many
    // packets: the leader, the data, the trailer. What did not come is missing. Aravis's own
    // n_missing_packets counts the packets after a frame's first gap instead (packets_after_gap).
    const std::uint64_t data = (std::uint64_t{setup_.payload} + setup_.packet_size - kGvspOverhead - 1) /
                               (setup_.packet_size - kGvspOverhead);
    const std::uint64_t expected = (accounted_ + s.frames_lost) * (data + 2);
    const std::uint64_t got = s.packets_received - std::min(s.packets_received, im.info(im.i_duplicated) + im.info(im.i_ignored));
    s.packets_missing = expected > got ? expected - got : 0;
  } else {
    s.packets_missing = s.packets_after_gap;
  }
  return s;
}

std::vector<GenicamDeviceInfo> genicam_list() {
  arv_update_device_list();
  std::vector<GenicamDeviceInfo> out;
  const auto s = [](const char* v) { return std::string(v != nullptr ? v : ""); };
  for (unsigned i = 0; i < arv_get_n_devices(); ++i) {
    const std::string proto = s(arv_get_device_protocol(i));
    out.push_back({s(arv_get_device_id(i)), s(arv_get_device_vendor(i)), s(arv_get_device_model(i)), s(arv_get_device_serial_nbr(i)),
                   proto == "GigEVision" ? "gige" : proto == "USB3Vision" ? "u3v" : proto, s(arv_get_device_address(i)),
                   s(arv_get_device_physical_id(i))});
  }
  return out;
}

}  // namespace seamstream::drivers
