// Scenario loading (toml++), validation, defaults, canonical text and digest.
#include "emu/scenario.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>
#include <toml++/toml.h>

#include "common/crc32.h"
#include "common/units.h"

namespace rins::emu {
namespace {

using namespace rins::units;

std::string pos_str(const std::string& file, const toml::source_region& r) {
  std::ostringstream o;
  o << file << ":" << r.begin.line << ":" << r.begin.column;
  return o.str();
}

[[noreturn]] void fail(const std::string& file, const toml::source_region& r, const std::string& what) {
  throw ScenarioError(pos_str(file, r) + ": " + what);
}

struct Ctx {
  std::string file;
};

// Reads a number (integer or float) from node v; checks range [lo, hi].
double get_num(const Ctx& c, const std::string& key, const toml::node& v, double lo, double hi) {
  std::optional<double> d;
  if (v.is_floating_point()) d = v.as_floating_point()->get();
  if (v.is_integer()) d = static_cast<double>(v.as_integer()->get());
  if (!d) fail(c.file, v.source(), "'" + key + "' must be a number");
  if (!std::isfinite(*d)) fail(c.file, v.source(), "'" + key + "' must be finite");
  if (*d < lo || *d > hi) {
    std::ostringstream o;
    o << "'" << key << "' = " << *d << " is out of range [" << lo << ", " << hi << "]";
    fail(c.file, v.source(), o.str());
  }
  return *d;
}

std::int64_t get_int(const Ctx& c, const std::string& key, const toml::node& v, std::int64_t lo,
                     std::int64_t hi) {
  if (!v.is_integer()) fail(c.file, v.source(), "'" + key + "' must be an integer");
  const std::int64_t x = v.as_integer()->get();
  if (x < lo || x > hi) {
    std::ostringstream o;
    o << "'" << key << "' = " << x << " is out of range [" << lo << ", " << hi << "]";
    fail(c.file, v.source(), o.str());
  }
  return x;
}

std::string get_str(const Ctx& c, const std::string& key, const toml::node& v) {
  if (!v.is_string()) fail(c.file, v.source(), "'" + key + "' must be a string");
  return v.as_string()->get();
}

bool get_bool(const Ctx& c, const std::string& key, const toml::node& v) {
  if (!v.is_boolean()) fail(c.file, v.source(), "'" + key + "' must be true or false");
  return v.as_boolean()->get();
}

const toml::table& get_table(const Ctx& c, const std::string& key, const toml::node& v) {
  if (!v.is_table()) fail(c.file, v.source(), "'" + key + "' must be a table");
  return *v.as_table();
}

// Flattens a (possibly nested via unquoted dotted keys) table into "a.b.c" -> node.
void flatten(const Ctx& c, const toml::table& t, const std::string& prefix,
             std::vector<std::pair<std::string, const toml::node*>>* out,
             std::vector<toml::source_region>* key_src) {
  for (auto&& [k, v] : t) {
    const std::string name = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
    if (v.is_table()) {
      flatten(c, *v.as_table(), name, out, key_src);
    } else {
      out->push_back({name, &v});
      key_src->push_back(k.source());
    }
  }
}

void read_params(const Ctx& c, const toml::table& t, const std::string& section, ImuParams* p) {
  std::vector<std::pair<std::string, const toml::node*>> kv;
  std::vector<toml::source_region> ks;
  flatten(c, t, "", &kv, &ks);
  std::set<std::string> seen;
  for (std::size_t n = 0; n < kv.size(); ++n) {
    const std::string& name = kv[n].first;
    const int idx = imu_param_index(name.c_str());
    if (idx < 0) fail(c.file, ks[n], "unknown parameter '" + name + "' in [" + section + "]");
    if (!seen.insert(name).second) fail(c.file, ks[n], "duplicate parameter '" + name + "'");
    const ImuParamInfo& info = imu_param_info(idx);
    // Generous physical bounds in reporting units (a typo by orders of magnitude is caught).
    double lim = 1e6;
    const std::string unit = info.unit;
    if (unit == "deg/h") lim = 1000.0;
    else if (unit == "ppm") lim = 1e5;
    else if (unit == "arcsec") lim = 36000.0;
    else if (unit == "ug") lim = 1e5;
    else if (unit == "ug/g^2") lim = 1e4;
    else if (unit == "(m/s^2)/(rad/s)") lim = 1e3;
    else if (unit == "mm") lim = 1000.0;
    else if (unit == "ms") lim = 10.0;
    const double v = get_num(c, section + "." + name, *kv[n].second, -lim, lim);
    imu_param_si(*p, idx) = v * info.si_per_unit;
  }
}

void check_unknown(const Ctx& c, const toml::table& t, const std::string& section,
                   std::initializer_list<const char*> allowed) {
  for (auto&& [k, v] : t) {
    (void)v;
    bool ok = false;
    for (const char* a : allowed) ok = ok || k.str() == a;
    if (!ok) {
      std::string list;
      for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
      fail(c.file, k.source(),
           "unknown key '" + std::string(k.str()) + "' in " + section + " (allowed: " + list + ")");
    }
  }
}

// An array of three numbers, each in [lo, hi].
void get_vec3(const Ctx& c, const std::string& key, const toml::node& v, double lo, double hi, double out[3]) {
  if (!v.is_array() || v.as_array()->size() != 3)
    fail(c.file, v.source(), "'" + key + "' must be an array of 3 numbers (base x, y, z or E, N, U)");
  for (int k = 0; k < 3; ++k)
    out[k] = get_num(c, key + "[" + std::to_string(k) + "]", *v.as_array()->get(static_cast<std::size_t>(k)), lo, hi);
}

double move_duration_s(double angle_rad, double rate_radps, double accel_radps2) {
  const double a = std::fabs(angle_rad);
  if (a == 0.0) return 0.0;
  if (a >= rate_radps * rate_radps / accel_radps2) return a / rate_radps + rate_radps / accel_radps2;
  return 2.0 * std::sqrt(a / accel_radps2);
}

}  // namespace

std::vector<Stage> table1_stages() {
  using A = GimbalAxis;
  const double d = kDeg_rad;
  const std::pair<A, double> t[18] = {
      {A::kOuter, 90}, {A::kOuter, 180}, {A::kOuter, 180}, {A::kInner, 90},  {A::kInner, 180},
      {A::kInner, 180}, {A::kOuter, 90}, {A::kOuter, 180}, {A::kOuter, 180}, {A::kOuter, 90},
      {A::kOuter, 90},  {A::kOuter, 90}, {A::kInner, 90},  {A::kInner, 90},  {A::kInner, 90},
      {A::kOuter, 90},  {A::kOuter, 90}, {A::kOuter, 90}};
  std::vector<Stage> s;
  for (const auto& e : t) s.push_back(Stage{e.first, e.second * d});
  return s;
}

Scenario default_scenario() {
  Scenario s;
  s.path.stages = table1_stages();
  s.source = "<default>";
  return s;
}

void validate_scenario(const Scenario& s) {
  auto bad = [&](const std::string& what) { throw ScenarioError(s.source + ": " + what); };
  auto in = [](double x, double lo, double hi) { return std::isfinite(x) && x >= lo && x <= hi; };
  if (s.schema != "rins-scenario/1") bad("schema must be \"rins-scenario/1\"");
  if (!in(s.site.lat_deg, -89.9, 89.9)) bad("site.latitude_deg out of range");
  if (!in(s.site.lon_deg, -180.0, 360.0)) bad("site.longitude_deg out of range");
  if (!in(s.site.height_m, -1000.0, 10000.0)) bad("site.height_m out of range");
  if (!in(s.timeline.coarse_alignment_s, 0, 1e6) || !in(s.timeline.fine_alignment_s, 0, 1e6))
    bad("timeline durations out of range");
  if (!in(s.path.rate_dps, 1e-3, 1000) || !in(s.path.accel_dps2, 1e-3, 1e5))
    bad("path.rate_dps / path.accel_dps2 out of range");
  if (!in(s.path.initial_static_s, 0, 1e6) || !in(s.path.stage_period_s, 1e-3, 1e6))
    bad("path.initial_static_s / stage_period_s out of range");
  const double r = s.path.rate_dps * kDeg_rad, a = s.path.accel_dps2 * kDeg_rad;
  for (std::size_t k = 0; k < s.path.stages.size(); ++k) {
    const double dur = move_duration_s(s.path.stages[k].angle_rad, r, a);
    if (!std::isfinite(s.path.stages[k].angle_rad) || dur > s.path.stage_period_s) {
      std::ostringstream o;
      o << "path.stages[" << k << "]: rotation takes " << dur << " s, longer than stage_period_s";
      bad(o.str());
    }
  }
  const Noise& n = s.noise;
  if (!in(n.gyro_arw_dpsh, 0, 10) || !in(n.gyro_bias_instability_dph, 0, 100) ||
      !in(n.accel_vrw_ugpsHz, 0, 1e5) || !in(n.accel_bias_instability_ug, 0, 1e5))
    bad("noise values out of range");
  const Board& b = s.board;
  if (!in(b.frame_rate_hz, 100, 100000)) bad("board.frame_rate_hz out of range [100, 100000]");
  if (!in(b.nav_rate_hz, 1, b.frame_rate_hz)) bad("board.nav_rate_hz out of range");
  const double ratio = b.frame_rate_hz / b.nav_rate_hz;
  if (std::fabs(ratio - std::round(ratio)) > 1e-9) bad("board.frame_rate_hz / nav_rate_hz must be an integer");
  if (!in(b.fog_lsb_rad, 1e-12, 1e-3)) bad("board.fog_lsb out of range");
  if (!in(b.fog_delay_s, 0, 0.1)) bad("board.fog_delay out of range [0, 100] ms");
  if (!in(b.fog_cutoff_hz, 1, 0.5 * b.frame_rate_hz)) bad("board.fog_cutoff_hz out of range (1 Hz .. Nyquist)");
  if (!in(b.piga_lsb_mps, 1e-9, 1.0)) bad("board.piga_lsb_mps out of range");
  if (b.piga_counter_bits < 8 || b.piga_counter_bits > 32) bad("board.piga_counter_bits out of range [8, 32]");
  if (b.encoder_bits < 1 || b.encoder_bits > 32) bad("board.encoder_bits out of range [1, 32]");
  if (!in(b.encoder_rate_hz, 1, 1e6)) bad("board.encoder_rate_hz out of range");
  if (!in(b.encoder_latency_s, 0, 0.01)) bad("board.encoder_latency out of range [0, 10] ms");
  if (b.outer_axis != 0 && b.outer_axis != 1) bad("board.outer_axis must be \"x\" or \"y\"");
  if (!in(b.base_heading_deg, -360, 360) || !in(b.base_pitch_deg, -10, 10) || !in(b.base_roll_deg, -10, 10))
    bad("board.base_heading_deg / base_pitch_deg / base_roll_deg out of range");
  for (int i = 0; i < kNumImuParams; ++i)
    if (!std::isfinite(imu_param_si(s.truth, i)) || !std::isfinite(imu_param_si(s.prior, i)))
      bad(std::string("non-finite parameter ") + imu_param_info(i).name);
  if (std::fabs(s.truth.accel_lag_s) > 0.01) bad("truth timing.accel_lag out of range");
  for (const Vec3& d : s.imu.accel_offset_m)
    if (!d.allFinite() || d.cwiseAbs().maxCoeff() > 1.0) bad("imu.accel_offsets_m out of range [-1, 1] m");
  const BaseMotion& m = s.base_motion;
  for (int k = 0; k < 3; ++k)
    if (!in(m.sway_amplitude_deg[k], 0, 5) || !in(m.sway_period_s[k], 0.1, 1000) || !in(m.sway_phase_deg[k], -360, 360) ||
        !in(m.vibration_amplitude_m[k], 0, 0.1) || !in(m.vibration_period_s[k], 0.01, 1000) ||
        !in(m.vibration_phase_deg[k], -360, 360))
      bad("base_motion sway/vibration values out of range");
  if (!in(m.random_angle_sigma_deg, 0, 1) || !in(m.random_angle_tau_s, 0.01, 1000) ||
      !in(m.random_displacement_sigma_m, 0, 0.1) || !in(m.random_displacement_tau_s, 0.01, 1000) ||
      !in(m.random_bandwidth_hz, 0.01, 50))
    bad("base_motion random values out of range");
}

Scenario parse_scenario(const std::string& text, const std::string& file) {
  Ctx c{file};
  toml::table root;
  try {
    root = toml::parse(text, file);
  } catch (const toml::parse_error& e) {
    throw ScenarioError(pos_str(file, e.source()) + ": " + std::string(e.description()));
  }
  Scenario s = default_scenario();
  s.source = file;
  check_unknown(c, root, "the top level",
                {"schema", "seed", "site", "timeline", "path", "truth", "prior", "imu", "noise", "board", "filter",
                 "base_motion", "alignment"});
  const toml::source_region root_src = root.source();
  if (auto* v = root.get("schema")) {
    s.schema = get_str(c, "schema", *v);
    if (s.schema != "rins-scenario/1")
      fail(file, v->source(), "schema '" + s.schema + "' is not supported (expected \"rins-scenario/1\")");
  } else {
    fail(file, root_src, "missing key 'schema' (\"rins-scenario/1\")");
  }
  if (auto* v = root.get("seed")) s.seed = static_cast<std::uint64_t>(get_int(c, "seed", *v, 0, INT64_MAX));

  if (auto* v = root.get("site")) {
    const auto& t = get_table(c, "site", *v);
    check_unknown(c, t, "[site]", {"latitude_deg", "longitude_deg", "height_m"});
    const char* req[3] = {"latitude_deg", "longitude_deg", "height_m"};
    for (const char* k : req)
      if (!t.get(k)) fail(file, t.source(), std::string("[site] is missing '") + k + "'");
    s.site.lat_deg = get_num(c, "site.latitude_deg", *t.get("latitude_deg"), -89.9, 89.9);
    s.site.lon_deg = get_num(c, "site.longitude_deg", *t.get("longitude_deg"), -180, 360);
    s.site.height_m = get_num(c, "site.height_m", *t.get("height_m"), -1000, 10000);
  } else {
    fail(file, root_src, "missing table [site] (latitude_deg, longitude_deg, height_m)");
  }

  if (auto* v = root.get("timeline")) {
    const auto& t = get_table(c, "timeline", *v);
    check_unknown(c, t, "[timeline]", {"coarse_alignment_s", "fine_alignment_s"});
    if (auto* x = t.get("coarse_alignment_s")) s.timeline.coarse_alignment_s = get_num(c, "timeline.coarse_alignment_s", *x, 0, 1e6);
    if (auto* x = t.get("fine_alignment_s")) s.timeline.fine_alignment_s = get_num(c, "timeline.fine_alignment_s", *x, 0, 1e6);
  }

  if (auto* v = root.get("path")) {
    const auto& t = get_table(c, "path", *v);
    s.path.given = true;
    check_unknown(c, t, "[path]", {"rate_dps", "accel_dps2", "initial_static_s", "stage_period_s", "stages"});
    if (auto* x = t.get("rate_dps")) s.path.rate_dps = get_num(c, "path.rate_dps", *x, 1e-3, 1000);
    if (auto* x = t.get("accel_dps2")) s.path.accel_dps2 = get_num(c, "path.accel_dps2", *x, 1e-3, 1e5);
    if (auto* x = t.get("initial_static_s")) s.path.initial_static_s = get_num(c, "path.initial_static_s", *x, 0, 1e6);
    if (auto* x = t.get("stage_period_s")) s.path.stage_period_s = get_num(c, "path.stage_period_s", *x, 1e-3, 1e6);
    if (auto* x = t.get("stages")) {
      if (!x->is_array()) fail(file, x->source(), "'path.stages' must be an array of {axis, angle_deg}");
      s.path.stages.clear();
      std::size_t k = 0;
      for (const toml::node& e : *x->as_array()) {
        const std::string nm = "path.stages[" + std::to_string(k++) + "]";
        const auto& st = get_table(c, nm, e);
        check_unknown(c, st, nm, {"axis", "angle_deg"});
        const toml::node* ax = st.get("axis");
        const toml::node* an = st.get("angle_deg");
        if (!ax || !an) fail(file, e.source(), nm + " needs both 'axis' and 'angle_deg'");
        const std::string a = get_str(c, nm + ".axis", *ax);
        Stage sg;
        if (a == "outer") sg.axis = GimbalAxis::kOuter;
        else if (a == "inner") sg.axis = GimbalAxis::kInner;
        else if (a == "x") sg.axis = GimbalAxis::kBodyX;
        else if (a == "y") sg.axis = GimbalAxis::kBodyY;
        else if (a == "z") sg.axis = GimbalAxis::kBodyZ;
        else
          fail(file, ax->source(),
               nm + ".axis must be \"outer\", \"inner\" (gimbal) or \"x\", \"y\", \"z\" (body axis, three-axis turntable), not \"" + a + "\"");
        sg.angle_rad = get_num(c, nm + ".angle_deg", *an, -3600, 3600) * kDeg_rad;
        // Check that the rotation fits into a stage period (with the rates given above).
        const double dur = move_duration_s(sg.angle_rad, s.path.rate_dps * kDeg_rad, s.path.accel_dps2 * kDeg_rad);
        if (dur > s.path.stage_period_s) {
          std::ostringstream o;
          o << nm << ": the rotation takes " << dur << " s, longer than stage_period_s = " << s.path.stage_period_s;
          fail(file, e.source(), o.str());
        }
        s.path.stages.push_back(sg);
      }
    }
  }

  if (auto* v = root.get("truth")) read_params(c, get_table(c, "truth", *v), "truth", &s.truth);
  if (auto* v = root.get("prior")) read_params(c, get_table(c, "prior", *v), "prior", &s.prior);

  if (auto* v = root.get("imu")) {
    const auto& t = get_table(c, "imu", *v);
    check_unknown(c, t, "[imu]", {"accel_offsets_m"});
    if (auto* x = t.get("accel_offsets_m")) {
      const toml::array* rows = x->as_array();
      if (!rows || rows->size() != 3)
        fail(file, x->source(), "'imu.accel_offsets_m' must be [[x, y, z], [x, y, z], [x, y, z]] (accel x, y, z)");
      for (std::size_t i = 0; i < 3; ++i) {
        const toml::array* r = (*rows)[i].as_array();
        if (!r || r->size() != 3)
          fail(file, (*rows)[i].source(), "'imu.accel_offsets_m[" + std::to_string(i) + "]' must be [x, y, z] (m)");
        for (std::size_t k = 0; k < 3; ++k)
          s.imu.accel_offset_m[i][static_cast<int>(k)] =
              get_num(c, "imu.accel_offsets_m[" + std::to_string(i) + "][" + std::to_string(k) + "]", (*r)[k], -1, 1);
      }
    }
  }

  if (auto* v = root.get("noise")) {
    std::vector<std::pair<std::string, const toml::node*>> kv;
    std::vector<toml::source_region> ks;
    flatten(c, get_table(c, "noise", *v), "", &kv, &ks);
    for (std::size_t n = 0; n < kv.size(); ++n) {
      const std::string& k = kv[n].first;
      const toml::node& x = *kv[n].second;
      if (k == "gyro.arw") s.noise.gyro_arw_dpsh = get_num(c, "noise.gyro.arw", x, 0, 10);
      else if (k == "gyro.bias_instability") s.noise.gyro_bias_instability_dph = get_num(c, "noise." + k, x, 0, 100);
      else if (k == "accel.vrw") s.noise.accel_vrw_ugpsHz = get_num(c, "noise." + k, x, 0, 1e5);
      else if (k == "accel.bias_instability") s.noise.accel_bias_instability_ug = get_num(c, "noise." + k, x, 0, 1e5);
      else fail(file, ks[n], "unknown key '" + k + "' in [noise] (allowed: gyro.arw, gyro.bias_instability, accel.vrw, accel.bias_instability)");
    }
  }

  if (auto* v = root.get("board")) {
    const auto& t = get_table(c, "board", *v);
    check_unknown(c, t, "[board]",
                  {"fog_lsb_arcsec", "fog_delay_ms", "fog_cutoff_hz", "piga_lsb_mps", "piga_counter_bits",
                   "encoder_bits", "encoder_rate_hz", "encoder_latency_us", "frame_rate_hz", "nav_rate_hz",
                   "outer_axis", "base_heading_deg", "base_pitch_deg", "base_roll_deg"});
    Board& b = s.board;
    if (auto* x = t.get("frame_rate_hz")) b.frame_rate_hz = get_num(c, "board.frame_rate_hz", *x, 100, 100000);
    if (auto* x = t.get("nav_rate_hz")) {
      b.nav_rate_hz = get_num(c, "board.nav_rate_hz", *x, 1, b.frame_rate_hz);
      const double ratio = b.frame_rate_hz / b.nav_rate_hz;
      if (std::fabs(ratio - std::round(ratio)) > 1e-9)
        fail(file, x->source(), "board.frame_rate_hz / board.nav_rate_hz must be an integer");
    }
    if (auto* x = t.get("fog_lsb_arcsec")) b.fog_lsb_rad = get_num(c, "board.fog_lsb_arcsec", *x, 1e-6, 100) * kArcsec_rad;
    if (auto* x = t.get("fog_delay_ms")) b.fog_delay_s = get_num(c, "board.fog_delay_ms", *x, 0, 100) * kMs_s;
    if (auto* x = t.get("fog_cutoff_hz")) b.fog_cutoff_hz = get_num(c, "board.fog_cutoff_hz", *x, 1, 0.5 * b.frame_rate_hz);
    if (auto* x = t.get("piga_lsb_mps")) b.piga_lsb_mps = get_num(c, "board.piga_lsb_mps", *x, 1e-9, 1.0);
    if (auto* x = t.get("piga_counter_bits")) b.piga_counter_bits = static_cast<int>(get_int(c, "board.piga_counter_bits", *x, 8, 32));
    if (auto* x = t.get("encoder_bits")) b.encoder_bits = static_cast<int>(get_int(c, "board.encoder_bits", *x, 1, 32));
    if (auto* x = t.get("encoder_rate_hz")) b.encoder_rate_hz = get_num(c, "board.encoder_rate_hz", *x, 1, 1e6);
    if (auto* x = t.get("encoder_latency_us")) b.encoder_latency_s = get_num(c, "board.encoder_latency_us", *x, 0, 10000) * 1e-6;
    if (auto* x = t.get("base_heading_deg")) b.base_heading_deg = get_num(c, "board.base_heading_deg", *x, -360, 360);
    if (auto* x = t.get("base_pitch_deg")) b.base_pitch_deg = get_num(c, "board.base_pitch_deg", *x, -10, 10);
    if (auto* x = t.get("base_roll_deg")) b.base_roll_deg = get_num(c, "board.base_roll_deg", *x, -10, 10);
    if (auto* x = t.get("outer_axis")) {
      const std::string a = get_str(c, "board.outer_axis", *x);
      if (a == "x") b.outer_axis = 0;
      else if (a == "y") b.outer_axis = 1;
      else fail(file, x->source(), "board.outer_axis must be \"x\" (base x, East) or \"y\" (base y, North), not \"" + a + "\"");
    }
  }
  if (auto* v = root.get("filter")) {
    const auto& t = get_table(c, "filter", *v);
    check_unknown(c, t, "[filter]",
                  {"model", "gyro_arw_dpsh", "accel_vrw_ugpsHz", "reference_attitude", "reference_attitude_tau_s",
                   "feedback_sigma_ratio", "velocity_rows", "lever_split_unobservable", "midpoint_linearisation",
                   "cycles_per_step", "size_prior_sigma_mm", "relinearise_fraction"});
    FilterOptions& f = s.filter;
    if (auto* x = t.get("model")) {
      f.model = get_str(c, "filter.model", *x);
      if (f.model != "paper" && f.model != "traditional" && f.model != "paper-size")
        fail(file, x->source(),
             "filter.model must be \"paper\", \"traditional\" or \"paper-size\", not \"" + f.model + "\"");
    }
    if (auto* x = t.get("gyro_arw_dpsh")) f.gyro_arw_dpsh = get_num(c, "filter.gyro_arw_dpsh", *x, 1e-8, 10);
    if (auto* x = t.get("accel_vrw_ugpsHz")) f.accel_vrw_ugpsHz = get_num(c, "filter.accel_vrw_ugpsHz", *x, 1e-6, 1e5);
    if (auto* x = t.get("reference_attitude")) {
      f.reference_attitude = get_str(c, "filter.reference_attitude", *x);
      if (f.reference_attitude != "auto" && f.reference_attitude != "always")
        fail(file, x->source(), "filter.reference_attitude must be \"auto\" or \"always\", not \"" +
                                    f.reference_attitude + "\"");
    }
    if (auto* x = t.get("reference_attitude_tau_s"))
      f.reference_attitude_tau_s = get_num(c, "filter.reference_attitude_tau_s", *x, 0, 1e5);
    if (auto* x = t.get("feedback_sigma_ratio")) f.feedback_sigma_ratio = get_num(c, "filter.feedback_sigma_ratio", *x, 0, 1e6);
    if (auto* x = t.get("velocity_rows")) f.velocity_rows = get_bool(c, "filter.velocity_rows", *x);
    if (auto* x = t.get("lever_split_unobservable"))
      f.lever_split_unobservable = get_bool(c, "filter.lever_split_unobservable", *x);
    if (auto* x = t.get("midpoint_linearisation"))
      f.midpoint_linearisation = get_bool(c, "filter.midpoint_linearisation", *x);
    if (auto* x = t.get("cycles_per_step")) f.cycles_per_step = static_cast<int>(get_int(c, "filter.cycles_per_step", *x, 1, 200));
    if (auto* x = t.get("relinearise_fraction"))
      f.relinearise_fraction = get_num(c, "filter.relinearise_fraction", *x, 0, 0.95);
    if (auto* x = t.get("size_prior_sigma_mm")) f.size_prior_sigma_mm = get_num(c, "filter.size_prior_sigma_mm", *x, 1e-3, 1000);
  }
  if (auto* v = root.get("base_motion")) {
    const auto& t = get_table(c, "base_motion", *v);
    check_unknown(c, t, "[base_motion]",
                  {"sway_amplitude_deg", "sway_period_s", "sway_phase_deg", "random_angle_sigma_deg",
                   "random_angle_tau_s", "vibration_amplitude_m", "vibration_period_s", "vibration_phase_deg",
                   "random_displacement_sigma_m", "random_displacement_tau_s", "random_bandwidth_hz"});
    BaseMotion& m = s.base_motion;
    if (auto* x = t.get("sway_amplitude_deg")) get_vec3(c, "base_motion.sway_amplitude_deg", *x, 0, 5, m.sway_amplitude_deg);
    if (auto* x = t.get("sway_period_s")) get_vec3(c, "base_motion.sway_period_s", *x, 0.1, 1000, m.sway_period_s);
    if (auto* x = t.get("sway_phase_deg")) get_vec3(c, "base_motion.sway_phase_deg", *x, -360, 360, m.sway_phase_deg);
    if (auto* x = t.get("random_angle_sigma_deg"))
      m.random_angle_sigma_deg = get_num(c, "base_motion.random_angle_sigma_deg", *x, 0, 1);
    if (auto* x = t.get("random_angle_tau_s")) m.random_angle_tau_s = get_num(c, "base_motion.random_angle_tau_s", *x, 0.01, 1000);
    if (auto* x = t.get("vibration_amplitude_m"))
      get_vec3(c, "base_motion.vibration_amplitude_m", *x, 0, 0.1, m.vibration_amplitude_m);
    if (auto* x = t.get("vibration_period_s")) get_vec3(c, "base_motion.vibration_period_s", *x, 0.01, 1000, m.vibration_period_s);
    if (auto* x = t.get("vibration_phase_deg")) get_vec3(c, "base_motion.vibration_phase_deg", *x, -360, 360, m.vibration_phase_deg);
    if (auto* x = t.get("random_displacement_sigma_m"))
      m.random_displacement_sigma_m = get_num(c, "base_motion.random_displacement_sigma_m", *x, 0, 0.1);
    if (auto* x = t.get("random_displacement_tau_s"))
      m.random_displacement_tau_s = get_num(c, "base_motion.random_displacement_tau_s", *x, 0.01, 1000);
    if (auto* x = t.get("random_bandwidth_hz")) m.random_bandwidth_hz = get_num(c, "base_motion.random_bandwidth_hz", *x, 0.01, 50);
  }
  if (auto* v = root.get("alignment")) {
    const auto& t = get_table(c, "alignment", *v);
    check_unknown(c, t, "[alignment]",
                  {"coarse_method", "zero_velocity_sigma_mps", "gyro_bias_sigma_dph", "accel_bias_sigma_ug"});
    AlignmentOptions& a = s.alignment;
    if (auto* x = t.get("coarse_method")) {
      a.coarse_method = get_str(c, "alignment.coarse_method", *x);
      if (a.coarse_method != "inertial" && a.coarse_method != "analytic")
        fail(file, x->source(), "alignment.coarse_method must be \"inertial\" or \"analytic\", not \"" + a.coarse_method + "\"");
    }
    if (auto* x = t.get("zero_velocity_sigma_mps"))
      a.zero_velocity_sigma_mps = get_num(c, "alignment.zero_velocity_sigma_mps", *x, 1e-9, 1);
    if (auto* x = t.get("gyro_bias_sigma_dph")) a.gyro_bias_sigma_dph = get_num(c, "alignment.gyro_bias_sigma_dph", *x, 1e-6, 100);
    if (auto* x = t.get("accel_bias_sigma_ug")) a.accel_bias_sigma_ug = get_num(c, "alignment.accel_bias_sigma_ug", *x, 1e-3, 1e5);
  }
  validate_scenario(s);
  return s;
}

Scenario load_scenario(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError(path + ": cannot open scenario file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_scenario(ss.str(), path);
}

const char* axis_name(GimbalAxis a) {
  switch (a) {
    case GimbalAxis::kOuter: return "outer";
    case GimbalAxis::kInner: return "inner";
    case GimbalAxis::kBodyX: return "x";
    case GimbalAxis::kBodyY: return "y";
    case GimbalAxis::kBodyZ: return "z";
  }
  return "?";
}

std::string canonical_text(const Scenario& s) {
  std::string o;
  char buf[128];
  auto put = [&](const char* k, double v) {
    std::snprintf(buf, sizeof buf, "%s=%.17g\n", k, v);
    o += buf;
  };
  o += "schema=" + s.schema + "\n";
  put("site.latitude_deg", s.site.lat_deg);
  put("site.longitude_deg", s.site.lon_deg);
  put("site.height_m", s.site.height_m);
  put("timeline.coarse_alignment_s", s.timeline.coarse_alignment_s);
  put("timeline.fine_alignment_s", s.timeline.fine_alignment_s);
  put("path.rate_dps", s.path.rate_dps);
  put("path.accel_dps2", s.path.accel_dps2);
  put("path.initial_static_s", s.path.initial_static_s);
  put("path.stage_period_s", s.path.stage_period_s);
  for (const Stage& st : s.path.stages) {
    std::snprintf(buf, sizeof buf, "path.stage=%s,%.17g\n", axis_name(st.axis),
                  st.angle_rad);
    o += buf;
  }
  for (int i = 0; i < kNumImuParams; ++i) put((std::string("truth.") + imu_param_info(i).name).c_str(), imu_param_si(s.truth, i));
  for (int i = 0; i < kNumImuParams; ++i) put((std::string("prior.") + imu_param_info(i).name).c_str(), imu_param_si(s.prior, i));
  put("noise.gyro.arw", s.noise.gyro_arw_dpsh);
  put("noise.gyro.bias_instability", s.noise.gyro_bias_instability_dph);
  put("noise.accel.vrw", s.noise.accel_vrw_ugpsHz);
  put("noise.accel.bias_instability", s.noise.accel_bias_instability_ug);
  put("board.fog_lsb_rad", s.board.fog_lsb_rad);
  put("board.fog_delay_s", s.board.fog_delay_s);
  put("board.fog_cutoff_hz", s.board.fog_cutoff_hz);
  put("board.piga_lsb_mps", s.board.piga_lsb_mps);
  put("board.piga_counter_bits", s.board.piga_counter_bits);
  put("board.encoder_bits", s.board.encoder_bits);
  put("board.encoder_rate_hz", s.board.encoder_rate_hz);
  put("board.encoder_latency_s", s.board.encoder_latency_s);
  put("board.frame_rate_hz", s.board.frame_rate_hz);
  put("board.nav_rate_hz", s.board.nav_rate_hz);
  put("board.outer_axis", s.board.outer_axis);
  // Base orientation: only when not the default, so digests of existing scenarios do not change.
  if (s.board.base_heading_deg != 0.0 || s.board.base_pitch_deg != 0.0 || s.board.base_roll_deg != 0.0) {
    put("board.base_heading_deg", s.board.base_heading_deg);
    put("board.base_pitch_deg", s.board.base_pitch_deg);
    put("board.base_roll_deg", s.board.base_roll_deg);
  }
  // Accelerometer offsets: only when not all zero (digests of existing scenarios do not change).
  if (s.imu.any())
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) {
        std::snprintf(buf, sizeof buf, "imu.accel_offsets_m[%d][%d]", i, k);
        const std::string key = buf;
        put(key.c_str(), s.imu.accel_offset_m[i][k]);
      }
  // Base motion: only when present (digests of still-base scenarios do not change).
  const BaseMotion& m = s.base_motion;
  if (m.active()) {
    for (int k = 0; k < 3; ++k) {
      const std::string ax = std::to_string(k);
      put(("base_motion.sway_amplitude_deg." + ax).c_str(), m.sway_amplitude_deg[k]);
      put(("base_motion.sway_period_s." + ax).c_str(), m.sway_period_s[k]);
      put(("base_motion.sway_phase_deg." + ax).c_str(), m.sway_phase_deg[k]);
      put(("base_motion.vibration_amplitude_m." + ax).c_str(), m.vibration_amplitude_m[k]);
      put(("base_motion.vibration_period_s." + ax).c_str(), m.vibration_period_s[k]);
      put(("base_motion.vibration_phase_deg." + ax).c_str(), m.vibration_phase_deg[k]);
    }
    put("base_motion.random_angle_sigma_deg", m.random_angle_sigma_deg);
    put("base_motion.random_angle_tau_s", m.random_angle_tau_s);
    put("base_motion.random_displacement_sigma_m", m.random_displacement_sigma_m);
    put("base_motion.random_displacement_tau_s", m.random_displacement_tau_s);
    put("base_motion.random_bandwidth_hz", m.random_bandwidth_hz);
  }
  return o;
}

std::uint32_t scenario_digest(const Scenario& s) {
  const std::string t = canonical_text(s);
  return crc32(t.data(), t.size());
}

}  // namespace rins::emu
