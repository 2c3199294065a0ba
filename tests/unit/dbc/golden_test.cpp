// The cantools golden vectors (../shared/dbc-corpus/golden): decode gives the same physical
// values (exact integers, bit-exact doubles, NaN == NaN), encode gives the same bytes.

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <bit>
#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <string>

#include "anglegw/dbc/codec.hpp"
#include "anglegw/dbc/parser.hpp"
#include "test_paths.hpp"

namespace {

using namespace anglegw::dbc;
using nlohmann::json;

std::filesystem::path corpus() { return anglegw::test::shared_dir() / "dbc-corpus"; }

std::filesystem::path find_dbc(const std::string& name) {
  for (const char* dir : {"cantools", "opendbc"}) {
    auto p = corpus() / dir / name;
    if (std::filesystem::exists(p)) return p;
  }
  return {};
}

std::vector<std::uint8_t> from_hex(const std::string& hex) {
  std::vector<std::uint8_t> out;
  for (std::size_t i = 0; i + 1 < hex.size(); i += 2)
    out.push_back(static_cast<std::uint8_t>(std::stoul(hex.substr(i, 2), nullptr, 16)));
  return out;
}

std::string to_hex(std::span<const std::uint8_t> data) {
  static const char* digits = "0123456789abcdef";
  std::string s;
  for (auto b : data) {
    s.push_back(digits[b >> 4]);
    s.push_back(digits[b & 15]);
  }
  return s;
}

// Golden JSON value -> Value (strings "NaN", "Infinity", "-Infinity").
Value golden_value(const json& j) {
  if (j.is_number_unsigned()) return Value::from_uint(j.get<std::uint64_t>());
  if (j.is_number_integer()) return Value::from_int(j.get<std::int64_t>());
  if (j.is_number_float()) return Value::from_double(j.get<double>());
  const auto s = j.get<std::string>();
  if (s == "NaN") return Value::from_double(std::numeric_limits<double>::quiet_NaN());
  if (s == "Infinity") return Value::from_double(std::numeric_limits<double>::infinity());
  return Value::from_double(-std::numeric_limits<double>::infinity());
}

std::string show(const Value& v) {
  char buf[64];
  switch (v.kind) {
    case Value::Kind::kInt: return std::to_string(v.i) + " (int)";
    case Value::Kind::kUint: return std::to_string(v.u) + " (uint)";
    case Value::Kind::kDouble: std::snprintf(buf, sizeof buf, "%.17g (double)", v.d); return buf;
  }
  return "?";
}

// Integers compare exactly (as integers); doubles bit for bit; NaN equals NaN.
bool same(const Value& golden, const Value& mine) {
  if (golden.kind != Value::Kind::kDouble) {
    if (mine.kind == Value::Kind::kDouble) return false;
    const bool gneg = golden.kind == Value::Kind::kInt && golden.i < 0;
    const bool mneg = mine.kind == Value::Kind::kInt && mine.i < 0;
    if (gneg != mneg) return false;
    const auto g = golden.kind == Value::Kind::kInt ? static_cast<std::uint64_t>(golden.i) : golden.u;
    const auto m = mine.kind == Value::Kind::kInt ? static_cast<std::uint64_t>(mine.i) : mine.u;
    return g == m;
  }
  if (mine.kind != Value::Kind::kDouble) return false;
  if (std::isnan(golden.d)) return std::isnan(mine.d);
  return std::bit_cast<std::uint64_t>(golden.d) == std::bit_cast<std::uint64_t>(mine.d);
}

struct Loaded {
  std::unique_ptr<Database> db;
  std::unique_ptr<Codec> codec;
};

TEST(DbcGolden, AllVectorsPassBitExact) {
  ANGLEGW_REQUIRE_SHARED();
  std::ifstream in(corpus() / "golden" / "cantools-golden.jsonl");
  ASSERT_TRUE(in) << "golden vectors missing";
  std::map<std::string, Loaded> files;
  std::size_t decodes = 0, encodes = 0, failures = 0, line_no = 0;
  std::string line;
  auto report = [&](const std::string& what) {
    if (++failures <= 40) ADD_FAILURE() << "line " << line_no << ": " << what;
  };
  while (std::getline(in, line)) {
    ++line_no;
    const json v = json::parse(line);
    const auto file = v["file"].get<std::string>();
    auto& loaded = files[file];
    if (!loaded.db) {
      auto path = find_dbc(file);
      ASSERT_FALSE(path.empty()) << file;
      auto db = load_file(path);
      ASSERT_TRUE(db.has_value()) << db.error().to_string();
      loaded.db = std::make_unique<Database>(std::move(db).value());
      loaded.codec = std::make_unique<Codec>(*loaded.db);
    }
    const auto id = v["frame_id"].get<std::uint32_t>();
    const bool extended = v["extended"].get<bool>();
    const MessageCodec* mc = loaded.codec->find(id, extended);
    if (!mc) {
      report(file + ": no message for id " + std::to_string(id));
      continue;
    }
    if (mc->message().name != v["message"].get<std::string>()) {
      report(file + ": id " + std::to_string(id) + " is " + mc->message().name);
      continue;
    }
    EXPECT_EQ(mc->message().is_fd, v["is_fd"].get<bool>()) << file << " " << mc->message().name;
    EXPECT_EQ(mc->length(), v["length"].get<std::uint32_t>()) << file << " " << mc->message().name;
    const auto data = from_hex(v["data"].get<std::string>());
    const Message& m = mc->message();
    if (v["kind"] == "decode") {
      ++decodes;
      std::vector<DecodedSignal> out(mc->signal_count());
      const DecodeResult r = mc->decode(data, out);
      if (!r.complete()) report(file + " " + m.name + ": decode flags " + std::to_string(r.flags));
      const json& sigs = v["signals"];
      const json& raws = v["raw"];
      std::size_t present = 0;
      for (std::size_t i = 0; i < out.size(); ++i) {
        const std::string& name = m.signals[i].name;
        if (!out[i].present) {
          if (sigs.contains(name)) report(file + " " + m.name + "." + name + ": not decoded");
          continue;
        }
        ++present;
        if (!sigs.contains(name)) {
          report(file + " " + m.name + "." + name + ": decoded but not in the active branch");
          continue;
        }
        const Value g = golden_value(sigs[name]);
        if (!same(g, out[i].physical))
          report(file + " " + m.name + "." + name + " data " + v["data"].get<std::string>() + ": physical " +
                 show(out[i].physical) + ", cantools " + show(g));
        const Value graw = golden_value(raws[name]);
        if (!same(graw, out[i].raw))
          report(file + " " + m.name + "." + name + ": raw " + show(out[i].raw) + ", cantools " + show(graw));
      }
      if (present != sigs.size()) report(file + " " + m.name + ": signal count differs");
    } else {
      ++encodes;
      std::vector<EncodeValue> values(mc->signal_count());
      for (const auto& [name, jv] : v["signals"].items()) {
        const std::int32_t idx = m.find_signal(name);
        if (idx < 0) {
          report(file + " " + m.name + ": unknown signal " + name);
          continue;
        }
        values[static_cast<std::size_t>(idx)] = EncodeValue::physical(golden_value(jv));
      }
      std::vector<std::uint8_t> payload(mc->length(), 0xAA);
      EncodeOptions options;
      options.check_physical_range = false;  // the vectors span the whole raw range
      const EncodeResult r = mc->encode(values, payload, options);
      if (!r.ok()) {
        report(file + " " + m.name + ": encode failed: " + std::string(to_string(r.status)) + " at signal " +
               (r.signal >= 0 ? m.signals[static_cast<std::size_t>(r.signal)].name : std::string("-")) + " (" +
               v["signals"].dump() + ")");
        continue;
      }
      if (to_hex(payload) != v["data"].get<std::string>())
        report(file + " " + m.name + ": encoded " + to_hex(payload) + ", cantools " + v["data"].get<std::string>() +
               " (" + v["signals"].dump() + ")");
    }
  }
  std::printf("golden: %zu decode + %zu encode vectors from %zu files, %zu failures\n", decodes, encodes,
              files.size(), failures);
  EXPECT_EQ(failures, 0u);
  EXPECT_GT(decodes, 20000u);
  EXPECT_GT(encodes, 10000u);
}

}  // namespace
