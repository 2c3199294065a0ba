// Versioned JSON calibration store with atomic writes and a last-good backup.
#include <anglegw/calib/store.hpp>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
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

double number(const json& j, const char* key, double lo, double hi) {
  if (!j.contains(key) || !j.at(key).is_number()) bad(std::string("missing or non-numeric \"") + key + "\"");
  const double v = j.at(key).get<double>();
  if (!std::isfinite(v) || v < lo || v > hi)
    bad(std::string("\"") + key + "\" = " + std::to_string(v) + " is out of range");
  return v;
}

std::string text(const json& j, const char* key) {
  if (!j.contains(key) || !j.at(key).is_string()) bad(std::string("missing or non-string \"") + key + "\"");
  return j.at(key).get<std::string>();
}

SensorParams params_from(const json& j) {
  SensorParams p;
  p.offset_x = number(j, "offset_x", -1e15, 1e15);
  p.offset_y = number(j, "offset_y", -1e15, 1e15);
  p.amplitude_x = number(j, "amplitude_x", 0.0, 1e15);
  p.amplitude_y = number(j, "amplitude_y", 0.0, 1e15);
  p.phase_x_deg = number(j, "phase_x_deg", -360.0, 360.0);
  p.phase_y_deg = number(j, "phase_y_deg", -360.0, 360.0);
  if (j.contains("harmonics")) {
    if (!j.at("harmonics").is_array()) bad("\"harmonics\" is not an array");
    for (const json& h : j.at("harmonics")) {
      const double order = number(h, "order", 2, kMaxHarmonicOrder);
      if (order != std::floor(order)) bad("harmonic order is not an integer");
      HarmonicTerm& t = p.harmonics[static_cast<std::size_t>(order)];
      t.x_cos = number(h, "x_cos", -1e15, 1e15);
      t.x_sin = number(h, "x_sin", -1e15, 1e15);
      t.y_cos = number(h, "y_cos", -1e15, 1e15);
      t.y_sin = number(h, "y_sin", -1e15, 1e15);
    }
  }
  if (validate(p) != CalibStatus::kOk) bad("parameters are not a valid sensor (amplitude 0 or |Δφ| >= 90°)");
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

Result<SensorCalibration, CalibError> parse_calibration(std::string_view input) {
  try {
    json doc = json::parse(input.begin(), input.end());
    if (!doc.is_object()) bad("not a JSON object");
    if (text(doc, "schema") != kStoreSchemaName) bad("schema is not \"" + std::string(kStoreSchemaName) + "\"");
    if (!doc.contains("version") || !doc.at("version").is_number_integer()) bad("missing \"version\"");
    const int version = doc.at("version").get<int>();
    if (version != kStoreSchemaVersion) bad("unsupported version " + std::to_string(version));
    const std::string sum = text(doc, "checksum");
    doc.erase("checksum");
    const std::string expect = checksum_of(doc);
    if (sum != expect) bad("checksum mismatch (" + sum + ", content gives " + expect + ")");

    SensorCalibration c;
    c.sensor_id = text(doc, "sensor_id");
    // Multi-turn values: a steering wheel turns a few times, a rotary table many; ±1e7° is absurd.
    c.zero_offset_deg = number(doc, "zero_offset_deg", -1e7, 1e7);
    if (!doc.contains("turn_count") || !doc.at("turn_count").is_number_integer()) bad("missing \"turn_count\"");
    c.turn_count = doc.at("turn_count").get<std::int64_t>();
    c.angle_deg = number(doc, "angle_deg", -1e7, 1e7);
    c.has_turn_state = doc.contains("has_turn_state") && doc.at("has_turn_state").is_boolean() &&
                       doc.at("has_turn_state").get<bool>();
    // Absent in stores of earlier versions: they cannot say the gateway stopped cleanly.
    c.clean_stop = doc.contains("clean_stop") && doc.at("clean_stop").is_boolean() && doc.at("clean_stop").get<bool>();
    if (!doc.contains("radius_band")) bad("missing \"radius_band\"");
    c.radius_band.min = number(doc.at("radius_band"), "min", 0.0, 100.0);
    c.radius_band.max = number(doc.at("radius_band"), "max", 0.0, 100.0);
    if (!(c.radius_band.min < c.radius_band.max)) bad("radius band min >= max");
    if (!doc.contains("harmonic_correction") || !doc.at("harmonic_correction").is_boolean())
      bad("missing \"harmonic_correction\"");
    c.harmonic_correction = doc.at("harmonic_correction").get<bool>();
    if (!doc.contains("eol") || !doc.at("eol").is_array()) bad("missing \"eol\" array");
    if (doc.at("eol").size() > kMaxTemperaturePoints) bad("more than 16 EOL sets");
    for (const json& e : doc.at("eol")) {
      EolRecord r;
      r.method = text(e, "method");
      r.temperature_c = number(e, "temperature_c", -60.0, 200.0);
      r.date = text(e, "date");
      r.sample_count = static_cast<std::uint64_t>(number(e, "sample_count", 0.0, 1e15));
      r.residual_rms_deg = number(e, "residual_rms_deg", 0.0, 360.0);
      r.residual_peak_deg = number(e, "residual_peak_deg", 0.0, 360.0);
      if (!e.contains("params")) bad("EOL set without \"params\"");
      r.params = params_from(e.at("params"));
      for (const EolRecord& other : c.eol)
        if (other.temperature_c == r.temperature_c) bad("two EOL sets at the same temperature");
      c.eol.push_back(std::move(r));
    }
    if (!doc.contains("online") || !doc.at("online").is_object()) bad("missing \"online\"");
    const json& o = doc.at("online");
    if (!o.contains("valid") || !o.at("valid").is_boolean()) bad("online state without \"valid\"");
    c.online.valid = o.at("valid").get<bool>();
    c.online.temperature_c = number(o, "temperature_c", -60.0, 200.0);
    c.online.d_offset_x = number(o, "d_offset_x", -1e15, 1e15);
    c.online.d_offset_y = number(o, "d_offset_y", -1e15, 1e15);
    c.online.d_amplitude_x = number(o, "d_amplitude_x", -1e15, 1e15);
    c.online.d_amplitude_y = number(o, "d_amplitude_y", -1e15, 1e15);
    c.online.d_phase_shift_deg = number(o, "d_phase_shift_deg", -90.0, 90.0);
    c.online.quality = number(o, "quality", 0.0, 1.0);
    c.online.updates = static_cast<std::uint64_t>(number(o, "updates", 0.0, 1.8e19));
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

}  // namespace anglegw::calib
