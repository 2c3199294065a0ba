// Versioned JSON calibration store with atomic writes and a last-good backup.
#include <anglegw/calib/store.hpp>

#include <anglegw/calib/online.hpp>
#include <anglegw/common/unit_id.hpp>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <algorithm>
#include <fstream>
#include <sstream>

namespace anglegw::calib {

namespace {

using nlohmann::json;

CalibError fail(CalibStatus s, std::string m) { return CalibError{s, std::move(m)}; }

std::uint32_t crc32(std::string_view data) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (unsigned char c : data) {
    crc ^= c;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

std::string checksum_of(const json& doc) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "crc32:%08x", static_cast<unsigned>(crc32(doc.dump())));
  return buf;
}

json params_json(const SensorParams& p) {
  json j = {{"offset_x", p.offset_x},       {"offset_y", p.offset_y},       {"amplitude_x", p.amplitude_x},
            {"amplitude_y", p.amplitude_y}, {"phase_x_deg", p.phase_x_deg}, {"phase_y_deg", p.phase_y_deg}};
  json h = json::array();
  for (int k = 2; k <= kMaxHarmonicOrder; ++k) {
    const HarmonicTerm& t = p.harmonics[static_cast<std::size_t>(k)];
    if (t.x_cos != 0.0 || t.x_sin != 0.0 || t.y_cos != 0.0 || t.y_sin != 0.0)
      h.push_back({{"order", k}, {"x_cos", t.x_cos}, {"x_sin", t.x_sin}, {"y_cos", t.y_cos}, {"y_sin", t.y_sin}});
  }
  j["harmonics"] = std::move(h);
  return j;
}

// Throws std::runtime_error (caught in parse_calibration) with a description of what is wrong.
[[noreturn]] void bad(const std::string& what) { throw std::runtime_error(what); }

std::string fmt_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// `at` is the key's path in the document ("online.", "eol[0].params."): a refusal names it.
double number(const json& j, const std::string& at, const char* key, double lo, double hi) {
  if (!j.contains(key) || !j.at(key).is_number()) bad("missing or non-numeric \"" + at + key + "\"");
  const double v = j.at(key).get<double>();
  if (!std::isfinite(v) || v < lo || v > hi)
    bad("\"" + at + key + "\" = " + fmt_number(v) + " is out of range [" + fmt_number(lo) + ", " + fmt_number(hi) + "]");
  return v;
}

std::string text(const json& j, const std::string& at, const char* key) {
  if (!j.contains(key) || !j.at(key).is_string()) bad("missing or non-string \"" + at + key + "\"");
  return j.at(key).get<std::string>();
}

// An EOL set within the model's envelope, as the from-scratch estimators judge a sensor (offsets
// within 55 % of A = √(Ax·Ay), Ax/Ay within 1/2.2…2.2, |Δφ| ≤ 48°): a set beyond it is no sensor
// the application note's model describes.
void check_envelope(const SensorParams& p, const std::string& at) {
  const OnlineEnvelope envelope;
  const double a = std::sqrt(p.amplitude_x * p.amplitude_y);
  const double max_offset = envelope.max_offset * a;
  if (std::fabs(p.offset_x) > max_offset)
    bad("\"" + at + "offset_x\" = " + fmt_number(p.offset_x) + " is beyond 55 % of the amplitude (" + fmt_number(max_offset) + ")");
  if (std::fabs(p.offset_y) > max_offset)
    bad("\"" + at + "offset_y\" = " + fmt_number(p.offset_y) + " is beyond 55 % of the amplitude (" + fmt_number(max_offset) + ")");
  const double ratio = p.amplitude_x / p.amplitude_y;
  if (ratio > envelope.max_amplitude_ratio || ratio * envelope.max_amplitude_ratio < 1.0)
    bad("\"" + at + "amplitude_x\" / \"" + at + "amplitude_y\" = " + fmt_number(ratio) + " is beyond 1/2.2…2.2");
  if (std::fabs(wrap_deg(p.phase_shift_deg())) > envelope.max_phase_shift_deg)
    bad("\"" + at + "phase_y_deg\" − \"" + at + "phase_x_deg\" = " + fmt_number(p.phase_shift_deg()) + "° is beyond ±48°");
}

// A harmonic coefficient beyond a quarter of its channel's amplitude is no Hall sensor's (they are
// a few per cent) and beyond what the angle-domain correction can invert.
constexpr double kMaxHarmonicFraction = 0.25;

SensorParams params_from(const json& j, const std::string& at) {
  SensorParams p;
  p.offset_x = number(j, at, "offset_x", -1e15, 1e15);
  p.offset_y = number(j, at, "offset_y", -1e15, 1e15);
  p.amplitude_x = number(j, at, "amplitude_x", 0.0, 1e15);
  p.amplitude_y = number(j, at, "amplitude_y", 0.0, 1e15);
  p.phase_x_deg = number(j, at, "phase_x_deg", -360.0, 360.0);
  p.phase_y_deg = number(j, at, "phase_y_deg", -360.0, 360.0);
  if (j.contains("harmonics")) {
    if (!j.at("harmonics").is_array()) bad("\"" + at + "harmonics\" is not an array");
    std::size_t index = 0;
    for (const json& h : j.at("harmonics")) {
      const std::string h_at = at + "harmonics[" + std::to_string(index++) + "].";
      const double order = number(h, h_at, "order", 2, kMaxHarmonicOrder);
      if (order != std::floor(order)) bad("\"" + h_at + "order\" is not an integer");
      HarmonicTerm& t = p.harmonics[static_cast<std::size_t>(order)];
      const double max_x = kMaxHarmonicFraction * p.amplitude_x, max_y = kMaxHarmonicFraction * p.amplitude_y;
      t.x_cos = number(h, h_at, "x_cos", -max_x, max_x);
      t.x_sin = number(h, h_at, "x_sin", -max_x, max_x);
      t.y_cos = number(h, h_at, "y_cos", -max_y, max_y);
      t.y_sin = number(h, h_at, "y_sin", -max_y, max_y);
    }
  }
  if (validate(p) != CalibStatus::kOk)
    bad("\"" + at + "\": parameters are not a valid sensor (amplitude 0 or |Δφ| >= 90°)");
  check_envelope(p, at);
  return p;
}

// A store is far smaller: more is not one (and is never read into memory).
constexpr off_t kMaxStoreBytes = 16 << 20;

const char* file_kind(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

// The whole file, refused at once when it is not a regular file (a directory, /dev/zero, a FIFO
// that would block the start): opened without blocking, judged by fstat of what was opened.
Result<std::string, CalibError> read_file(const std::filesystem::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
  if (fd < 0) {
    if (errno == ENOENT || errno == ENOTDIR) return unexpected(fail(CalibStatus::kNotFound, path.string() + ": no such file"));
    return unexpected(fail(CalibStatus::kIoError, path.string() + ": cannot open: " + std::strerror(errno)));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode) || st.st_size > kMaxStoreBytes) {
    const std::string why = !S_ISREG(st.st_mode) ? std::string("is ") + file_kind(st.st_mode) + ", not a regular file"
                                                 : "is larger than a calibration store can be (" +
                                                       std::to_string(st.st_size) + " bytes)";
    ::close(fd);
    return unexpected(fail(CalibStatus::kIoError, path.string() + ": refused: " + why));
  }
  std::string text(static_cast<std::size_t>(st.st_size), '\0');
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::read(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int error = errno;
      ::close(fd);
      return unexpected(fail(CalibStatus::kIoError, path.string() + ": read error: " + std::strerror(error)));
    }
    if (n == 0) break;  // shrank meanwhile: what is there is checked by the parser
    done += static_cast<std::size_t>(n);
  }
  ::close(fd);
  text.resize(done);
  return text;
}

CalibError sys_error(const std::string& what, const std::filesystem::path& p) {
  return fail(CalibStatus::kIoError, what + " " + p.string() + ": " + std::strerror(errno));
}

Result<void, CalibError> fsync_dir(const std::filesystem::path& dir) {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return unexpected(sys_error("open directory", dir));
  const int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) return unexpected(sys_error("fsync directory", dir));
  return {};
}

void stage(const StoreHooks& hooks, std::string_view name) {
  if (hooks.on_stage) hooks.on_stage(name);
}

}  // namespace

CalibrationSet SensorCalibration::to_set() const {
  CalibrationSet set;
  for (const EolRecord& r : eol) set.points.push_back({r.temperature_c, r.params});
  set.online = online;
  set.zero_offset_deg = zero_offset_deg;
  set.radius_band = radius_band;
  set.harmonic_correction = harmonic_correction;
  return set;
}

std::string serialize_calibration(const SensorCalibration& c) {
  json doc;
  doc["schema"] = std::string(kStoreSchemaName);
  doc["version"] = kStoreSchemaVersion;
  doc["sensor_id"] = c.sensor_id;
  if (c.sensor_number > 0) doc["sensor_number"] = c.sensor_number;
  doc["unit_id"] = c.unit_id.empty() ? json(nullptr) : json(c.unit_id);
  doc["zero_offset_deg"] = c.zero_offset_deg;
  doc["turn_count"] = c.turn_count;
  doc["angle_deg"] = c.angle_deg;
  doc["has_turn_state"] = c.has_turn_state;
  doc["clean_stop"] = c.clean_stop;
  doc["radius_band"] = {{"min", c.radius_band.min}, {"max", c.radius_band.max}};
  doc["harmonic_correction"] = c.harmonic_correction;
  json eol = json::array();
  for (const EolRecord& r : c.eol) {
    eol.push_back({{"method", r.method},
                   {"temperature_c", r.temperature_c},
                   {"date", r.date},
                   {"sample_count", r.sample_count},
                   {"residual_rms_deg", r.residual_rms_deg},
                   {"residual_peak_deg", r.residual_peak_deg},
                   {"params", params_json(r.params)}});
  }
  doc["eol"] = std::move(eol);
  const OnlineState& o = c.online;
  doc["online"] = {{"valid", o.valid},
                   {"temperature_c", o.temperature_c},
                   {"d_offset_x", o.d_offset_x},
                   {"d_offset_y", o.d_offset_y},
                   {"d_amplitude_x", o.d_amplitude_x},
                   {"d_amplitude_y", o.d_amplitude_y},
                   {"d_phase_shift_deg", o.d_phase_shift_deg},
                   {"quality", o.quality},
                   {"updates", o.updates}};
  doc["checksum"] = checksum_of(doc);
  return doc.dump(2) + "\n";
}

namespace {

// Version 1 named its sensor only in sensor_id: "N" (the gateway) or "sensorN" (calibrate).
int sensor_number_of_v1(const std::string& sensor_id) {
  std::string_view digits = sensor_id;
  if (digits.starts_with("sensor")) digits.remove_prefix(6);
  if (digits.empty() || digits.size() > 3) return 0;
  int n = 0;
  for (const char c : digits) {
    if (c < '0' || c > '9') return 0;
    n = 10 * n + (c - '0');
  }
  return n;
}

void read_identity(const json& doc, int version, SensorCalibration& c) {
  if (version == 1) {
    c.sensor_number = sensor_number_of_v1(c.sensor_id);
    return;
  }
  if (doc.contains("sensor_number")) {
    if (!doc.at("sensor_number").is_number_integer()) bad("\"sensor_number\" is not an integer");
    const auto n = doc.at("sensor_number").get<std::int64_t>();
    if (n < 1 || n > 255) bad("\"sensor_number\" = " + std::to_string(n) + " is out of range [1, 255]");
    c.sensor_number = static_cast<int>(n);
  }
  if (doc.contains("unit_id") && !doc.at("unit_id").is_null()) {
    if (!doc.at("unit_id").is_string()) bad("\"unit_id\" is not a string");
    c.unit_id = doc.at("unit_id").get<std::string>();
    if (!is_valid_unit_id(c.unit_id)) bad("\"unit_id\" must be 1 to 32 of A-Z a-z 0-9 . _ -");
  }
}

void read_turn(const json& doc, int version, SensorCalibration& c) {
  // Multi-turn values: a steering wheel turns a few times, a rotary table many; ±1e7° is absurd.
  c.zero_offset_deg = number(doc, "", "zero_offset_deg", -1e7, 1e7);
  if (!doc.contains("turn_count") || !doc.at("turn_count").is_number_integer()) bad("missing \"turn_count\"");
  c.turn_count = doc.at("turn_count").get<std::int64_t>();
  c.angle_deg = number(doc, "", "angle_deg", -1e7, 1e7);
  c.has_turn_state = doc.contains("has_turn_state") && doc.at("has_turn_state").is_boolean() &&
                     doc.at("has_turn_state").get<bool>();
  // Absent in stores of earlier versions: they cannot say the gateway stopped cleanly.
  c.clean_stop = doc.contains("clean_stop") && doc.at("clean_stop").is_boolean() && doc.at("clean_stop").get<bool>();
  // The turn is the one whose (−180°, 180°] window holds the angle.
  const double window = c.angle_deg - 360.0 * static_cast<double>(c.turn_count);
  if (c.has_turn_state && !(window > -180.0 - 1e-6 && window <= 180.0 + 1e-6))
    bad("\"turn_count\" = " + std::to_string(c.turn_count) + " is not the turn of \"angle_deg\" = " + fmt_number(c.angle_deg));
  if (version == 1) {
    // Which turn a version-1 store's gateway left is unknown (no start or clean-stop record).
    c.has_turn_state = true;
    c.clean_stop = false;
  }
}

void read_eol(const json& doc, SensorCalibration& c) {
  if (!doc.contains("eol") || !doc.at("eol").is_array()) bad("missing \"eol\" array");
  if (doc.at("eol").size() > kMaxTemperaturePoints) bad("more than 16 EOL sets");
  std::size_t index = 0;
  for (const json& e : doc.at("eol")) {
    const std::string at = "eol[" + std::to_string(index++) + "].";
    EolRecord r;
    r.method = text(e, at, "method");
    r.temperature_c = number(e, at, "temperature_c", -60.0, 200.0);
    r.date = text(e, at, "date");
    r.sample_count = static_cast<std::uint64_t>(number(e, at, "sample_count", 0.0, 1e15));
    r.residual_rms_deg = number(e, at, "residual_rms_deg", 0.0, 360.0);
    r.residual_peak_deg = number(e, at, "residual_peak_deg", 0.0, 360.0);
    if (!e.contains("params")) bad("\"" + at + "params\" missing");
    r.params = params_from(e.at("params"), at + "params.");
    for (const EolRecord& other : c.eol)
      if (other.temperature_c == r.temperature_c) bad("two EOL sets at the same temperature");
    c.eol.push_back(std::move(r));
  }
}

// The online corrections within the bounds the online estimators accept them in (OnlineBounds'
// deviations from EOL), of the largest EOL amplitude: an estimator never leaves them. Without an
// EOL set the gateway does not use a stored online state (it adapts from scratch): finite is all.
void read_online(const json& doc, SensorCalibration& c) {
  if (!doc.contains("online") || !doc.at("online").is_object()) bad("missing \"online\"");
  const json& o = doc.at("online");
  const std::string at = "online.";
  if (!o.contains("valid") || !o.at("valid").is_boolean()) bad("online state without \"valid\"");
  c.online.valid = o.at("valid").get<bool>();
  c.online.temperature_c = number(o, at, "temperature_c", -60.0, 200.0);
  const OnlineBounds bounds;
  double ax = 1e15, ay = 1e15, a = 1e15, phase = 90.0;
  if (!c.eol.empty() && c.online.valid) {
    ax = ay = a = 0.0;
    for (const EolRecord& r : c.eol) {
      ax = std::max(ax, r.params.amplitude_x);
      ay = std::max(ay, r.params.amplitude_y);
      a = std::max(a, std::sqrt(r.params.amplitude_x * r.params.amplitude_y));
    }
    constexpr double kRoundingMargin = 1.0 + 1e-9;
    ax *= bounds.max_amplitude_dev * kRoundingMargin;
    ay *= bounds.max_amplitude_dev * kRoundingMargin;
    a *= bounds.max_offset_dev * kRoundingMargin;
    phase = bounds.max_phase_dev_deg * kRoundingMargin;
  }
  c.online.d_offset_x = number(o, at, "d_offset_x", -a, a);
  c.online.d_offset_y = number(o, at, "d_offset_y", -a, a);
  c.online.d_amplitude_x = number(o, at, "d_amplitude_x", -ax, ax);
  c.online.d_amplitude_y = number(o, at, "d_amplitude_y", -ay, ay);
  c.online.d_phase_shift_deg = number(o, at, "d_phase_shift_deg", -phase, phase);
  c.online.quality = number(o, at, "quality", 0.0, 1.0);
  c.online.updates = static_cast<std::uint64_t>(number(o, at, "updates", 0.0, 1.8e19));
}

}  // namespace

Result<SensorCalibration, CalibError> parse_calibration(std::string_view input) {
  try {
    json doc = json::parse(input.begin(), input.end());
    if (!doc.is_object()) bad("not a JSON object");
    if (text(doc, "", "schema") != kStoreSchemaName) bad("schema is not \"" + std::string(kStoreSchemaName) + "\"");
    if (!doc.contains("version") || !doc.at("version").is_number_integer()) bad("missing \"version\"");
    const auto version = doc.at("version").get<std::int64_t>();
    if (version < kOldestStoreSchemaVersion || version > kStoreSchemaVersion)
      bad("\"version\" = " + std::to_string(version) + " is not supported (" + std::to_string(kOldestStoreSchemaVersion) +
          " to " + std::to_string(kStoreSchemaVersion) + ")");
    const std::string sum = text(doc, "", "checksum");
    doc.erase("checksum");
    const std::string expect = checksum_of(doc);
    if (sum != expect) bad("checksum mismatch (" + sum + ", content gives " + expect + ")");

    SensorCalibration c;
    c.format_version = static_cast<int>(version);
    c.sensor_id = text(doc, "", "sensor_id");
    read_identity(doc, c.format_version, c);
    read_turn(doc, c.format_version, c);
    if (!doc.contains("radius_band")) bad("missing \"radius_band\"");
    c.radius_band.min = number(doc.at("radius_band"), "radius_band.", "min", 0.0, 100.0);
    c.radius_band.max = number(doc.at("radius_band"), "radius_band.", "max", 0.0, 100.0);
    if (!(c.radius_band.min < c.radius_band.max)) bad("\"radius_band.min\" >= \"radius_band.max\"");
    if (!doc.contains("harmonic_correction") || !doc.at("harmonic_correction").is_boolean())
      bad("missing \"harmonic_correction\"");
    c.harmonic_correction = doc.at("harmonic_correction").get<bool>();
    read_eol(doc, c);
    read_online(doc, c);
    return c;
  } catch (const json::exception& e) {
    return unexpected(fail(CalibStatus::kCorrupt, std::string("invalid JSON: ") + e.what()));
  } catch (const std::exception& e) {
    return unexpected(fail(CalibStatus::kCorrupt, e.what()));
  }
}

std::filesystem::path store_path_for(const std::filesystem::path& path, int sensor_number) {
  if (sensor_number == 1) return path;
  std::filesystem::path result = path;
  return result.replace_filename(path.stem().string() + ".sensor" + std::to_string(sensor_number) +
                                 path.extension().string());
}

std::filesystem::path backup_path(const std::filesystem::path& path) {
  std::filesystem::path p = path;
  p += ".bak";
  return p;
}

std::filesystem::path temporary_prefix(const std::filesystem::path& path) {
  std::filesystem::path p = path;
  p += ".tmp.";
  return p;
}

Result<void, CalibError> save_calibration(const std::filesystem::path& path, const SensorCalibration& calibration,
                                          const StoreHooks& hooks) {
  const std::string data = serialize_calibration(calibration);
  // A store the next load would refuse is never written (it would replace a good one).
  if (auto check = parse_calibration(data); !check)
    return unexpected(fail(CalibStatus::kCorrupt, path.string() + ": not written, it would not load: " + check.error().message));
  const std::filesystem::path bak = backup_path(path);
  std::filesystem::path dir = path.parent_path();

  // A name no other writer uses (mkstemp: O_EXCL), readable like the store.
  std::string name = temporary_prefix(path).string() + "XXXXXX";
  const int fd = ::mkostemp(name.data(), O_CLOEXEC);
  const std::filesystem::path tmp = name;
  if (fd < 0) return unexpected(sys_error("create", tmp));
  if (::fchmod(fd, 0644) != 0) {
    const CalibError e = sys_error("chmod", tmp);
    ::close(fd);
    ::unlink(tmp.c_str());
    return unexpected(e);
  }
  std::size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const CalibError e = sys_error("write", tmp);
      ::close(fd);
      ::unlink(tmp.c_str());
      return unexpected(e);
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) {
    const CalibError e = sys_error("fsync", tmp);
    ::close(fd);
    ::unlink(tmp.c_str());
    return unexpected(e);
  }
  if (::close(fd) != 0) {
    const CalibError e = sys_error("close", tmp);
    ::unlink(tmp.c_str());
    return unexpected(e);
  }
  stage(hooks, "tmp_written");

  // Keep the current file as the last good copy, but only when it is good: a corrupt main file must
  // not replace a good backup. A hard link under a unique name, renamed over the backup: the main
  // file and a backup are never absent.
  if (auto current = read_file(path); current && parse_calibration(*current)) {
    const std::filesystem::path link = tmp.string() + ".bak";
    if (::link(path.c_str(), link.c_str()) != 0) {
      // ENOENT: another writer replaced the file meanwhile (and kept its own backup of it).
      if (errno != ENOENT) {
        const CalibError e = sys_error("link backup", link);
        ::unlink(tmp.c_str());
        return unexpected(e);
      }
    } else if (::rename(link.c_str(), bak.c_str()) != 0) {
      const CalibError e = sys_error("rename backup", bak);
      ::unlink(link.c_str());
      ::unlink(tmp.c_str());
      return unexpected(e);
    } else {
      ::unlink(link.c_str());  // rename() leaves it when the backup already was this very file
    }
  }
  stage(hooks, "backup_linked");
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const CalibError e = sys_error("rename", tmp);
    ::unlink(tmp.c_str());
    return unexpected(e);
  }
  stage(hooks, "renamed");
  if (auto r = fsync_dir(dir); !r) return r;
  stage(hooks, "dir_synced");
  return {};
}

Result<LoadedCalibration, CalibError> load_calibration(const std::filesystem::path& path) {
  LoadedCalibration out;
  std::string main_reason;
  bool main_missing = false;
  bool main_unreadable = false;  // an I/O error, not bad content: the error keeps kIoError
  if (auto text_main = read_file(path)) {
    auto parsed = parse_calibration(*text_main);
    if (parsed) {
      out.calibration = std::move(parsed).value();
      out.source = path;
      return out;
    }
    main_reason = parsed.error().message;
  } else {
    main_missing = text_main.error().status == CalibStatus::kNotFound;
    main_unreadable = text_main.error().status == CalibStatus::kIoError;
    main_reason = text_main.error().message;
  }
  const std::filesystem::path bak = backup_path(path);
  auto text_bak = read_file(bak);
  if (!text_bak) {
    if (main_missing && text_bak.error().status == CalibStatus::kNotFound)
      return unexpected(fail(CalibStatus::kNotFound, path.string() + ": no calibration file and no backup"));
    return unexpected(fail(main_unreadable ? CalibStatus::kIoError : CalibStatus::kCorrupt,
                           path.string() + ": " + main_reason + "; backup " + bak.string() + ": " +
                               text_bak.error().message));
  }
  auto parsed = parse_calibration(*text_bak);
  if (!parsed)
    return unexpected(fail(CalibStatus::kCorrupt, path.string() + ": " + main_reason + "; backup " + bak.string() +
                                                       ": " + parsed.error().message));
  out.calibration = std::move(parsed).value();
  out.source = bak;
  out.from_backup = true;
  out.warnings.push_back("calibration " + path.string() + " rejected (" + main_reason + "); using last good copy " +
                         bak.string());
  return out;
}

Result<std::vector<std::string>, CalibError> check_owner(const LoadedCalibration& loaded, const StoreOwner& owner) {
  const SensorCalibration& c = loaded.calibration;
  const std::string file = loaded.source.string();
  std::vector<std::string> warnings;
  if (c.sensor_number != 0 && c.sensor_number != owner.sensor_number) {
    return unexpected(fail(CalibStatus::kCorrupt, file + ": \"sensor_number\" = " + std::to_string(c.sensor_number) +
                                                      ": the store of sensor " + std::to_string(c.sensor_number) +
                                                      ", not of sensor " + std::to_string(owner.sensor_number)));
  }
  if (c.unit_id.empty()) {
    if (!owner.unit_id.empty()) {
      return unexpected(fail(CalibStatus::kCorrupt,
                             file + ": \"unit_id\": the store records no sensor unit, and unit_id = \"" + owner.unit_id +
                                 "\" is configured: calibrate this unit into it (anglegw calibrate --unit-id " +
                                 owner.unit_id + ")"));
    }
    warnings.push_back(file + ": the store records no sensor unit (unit_id): a store of another unit would go unnoticed; "
                              "set [[sensor]] unit_id and calibrate with --unit-id");
  } else if (!owner.unit_id.empty() && c.unit_id != owner.unit_id) {
    const std::string what = file + ": \"unit_id\" = \"" + c.unit_id + "\": the store of another sensor unit (unit_id = \"" +
                             owner.unit_id + "\" is configured)";
    if (!owner.accept_foreign)
      return unexpected(fail(CalibStatus::kCorrupt, what + "; run --accept-foreign-store uses it anyway"));
    warnings.push_back(what + "; used as --accept-foreign-store asks");
  }
  if (c.format_version < kStoreSchemaVersion)
    warnings.push_back(file + ": a store of format version " + std::to_string(c.format_version) +
                       ": the turn is unknown until SET_ZERO; the next save writes version " +
                       std::to_string(kStoreSchemaVersion));
  return warnings;
}

}  // namespace anglegw::calib
