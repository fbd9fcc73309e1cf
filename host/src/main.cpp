// rins: host tool for the navigation board (or rins-emu hil). docs/host-tools.md describes every
// subcommand. Exit status (interfaces.md section 1): 0 ok, 2 bad usage or input, 3 board busy (another
// client of rins-emu hil holds a write in progress), 1 other failures; every failure is one line on stderr.
#include <CLI/CLI.hpp>
#include <fcntl.h>
#include <sys/random.h>
#include <unistd.h>

#include <chrono>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <fstream>
#include <iostream>
#include <iterator>
#include <thread>

#include "calib_json.h"
#include "client.h"
#include "link_capture.h"
#include "common/imu_params.h"
#include "link/auth.h"
#include "link/dev_key.h"
#include "link/sha256.h"
#include "report.h"
#include "transport.h"

using namespace rins;
using namespace rins::host;

namespace {

struct Globals {
  std::string link = "tcp://127.0.0.1:5760";
  std::string key_file;
  int timeout_ms = 2000;
};

Key global_key(const Globals& g) { return g.key_file.empty() ? default_dev_key() : load_key_file(g.key_file); }

void print_warning(const char* w) { std::fprintf(stderr, "rins: %s\n", w); }

LinkClient connect(const Globals& g) {
  LinkClient c(open_transport(g.link), global_key(g), g.timeout_ms);
  c.on_warning = print_warning;  // before the first command signed with the development key
  return c;
}

// rins keygen: a new random board key (32 bytes from getrandom(2)) as 64 hex digits, mode 0600;
// an existing file is never overwritten.
void keygen(const std::string& path) {
  std::uint8_t k[32];
  for (std::size_t got = 0; got < sizeof k;) {
    const ssize_t n = ::getrandom(k + got, sizeof k - got, 0);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(std::string("getrandom: ") + std::strerror(errno));
    }
    got += static_cast<std::size_t>(n);
  }
  std::string hex;
  static const char kHex[] = "0123456789abcdef";
  for (std::uint8_t b : k) {
    hex += kHex[b >> 4];
    hex += kHex[b & 15u];
  }
  hex += '\n';
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
  if (fd < 0) {
    if (errno == EEXIST) throw InputError(path + ": exists (a key is never overwritten)");
    throw std::runtime_error(path + ": cannot create (" + std::strerror(errno) + ")");
  }
  const bool ok = ::write(fd, hex.data(), hex.size()) == static_cast<ssize_t>(hex.size());
  if (::close(fd) != 0 || !ok) {
    ::unlink(path.c_str());
    throw std::runtime_error(path + ": cannot write the key");
  }
  std::printf("%s: new 32-byte board key (keep it secret; provision the board with it)\n", path.c_str());
}

void progress_bar(const char* what, double frac, const std::string& extra) {
  frac = std::min(1.0, std::max(0.0, frac));
  const int width = 40, fill = static_cast<int>(frac * width + 0.5);
  std::string bar(static_cast<std::size_t>(fill), '#');
  bar.append(static_cast<std::size_t>(width - fill), '.');
  if (isatty(STDERR_FILENO)) std::fprintf(stderr, "\r%s [%s] %5.1f%% %s   ", what, bar.c_str(), 100.0 * frac, extra.c_str());
  else std::fprintf(stderr, "%s [%s] %5.1f%% %s\n", what, bar.c_str(), 100.0 * frac, extra.c_str());
  std::fflush(stderr);
}

void print_status(const link::StatusInfo& s) {
  std::printf("firmware      %u.%u.%u (protocol %u)\n", s.fw_version >> 16, (s.fw_version >> 8) & 0xFF,
              s.fw_version & 0xFF, s.protocol);
  std::printf("board id      0x%08X\n", s.board_id);
  std::printf("mode          %s\n", link::link_mode_name(s.mode));
  std::printf("calibration   %s, %.1f %% (%.0f of %.0f s)\n", link::cal_state_name(s.cal_state),
              100.0 * s.cal_progress, s.cal_elapsed_s, s.cal_total_s);
  std::printf("uptime        %.3f s\n", s.uptime_ms / 1000.0);
  std::printf("telemetry     %.1f Hz\n", s.telemetry_rate_hz);
  std::printf("link          rx %u frames, %u bad CRC, %u refused auth, %u tx dropped\n", s.rx_frames,
              s.rx_crc_errors, s.auth_failures, s.tx_dropped);
  std::printf("auth counter  %llu\n", static_cast<unsigned long long>(s.auth_counter));
}

std::vector<std::uint8_t> read_file_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path + ": cannot open");
  return std::vector<std::uint8_t>((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

void write_text(const std::string& path, const std::string& text) {
  if (path == "-") {
    std::cout << text;
    return;
  }
  std::ofstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot write");
  f << text;
}

std::uint32_t parse_version(const std::string& v) {
  unsigned a = 0, b = 0, c = 0;
  char extra;
  if (std::sscanf(v.c_str(), "%u.%u.%u%c", &a, &b, &c, &extra) != 3 || a > 255 || b > 255 || c > 255)
    throw InputError("--version: expected MAJOR.MINOR.PATCH, got '" + v + "'");
  return (a << 16) | (b << 8) | c;
}

bool cal_finished(std::uint8_t s) {
  return s == static_cast<std::uint8_t>(link::CalState::kDone) ||
         s == static_cast<std::uint8_t>(link::CalState::kAborted) ||
         s == static_cast<std::uint8_t>(link::CalState::kFailed);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"rins: talk to the rotational-INS navigation board (or rins-emu hil) over TCP, USB or CAN"};
  app.set_version_flag("--version", std::string("rins ") + RINS_VERSION);
  app.require_subcommand(1);
  Globals g;
  app.add_option("--link", g.link, "tcp://HOST:PORT | usb[://VID:PID] | can://IFACE[?tx=ID&rx=ID]")
      ->envname("RINS_LINK")
      ->capture_default_str();
  app.add_option("--key", g.key_file, "MAC key file (32-64 raw bytes or hex); default: the development key")
      ->envname("RINS_LINK_KEY");
  app.add_option("--timeout-ms", g.timeout_ms, "answer timeout per request")->capture_default_str()->check(CLI::Range(1, 600000));

  auto* status = app.add_subcommand("status", "Show the board's mode, calibration progress and link statistics");
  status->callback([&] { print_status(connect(g).status()); });

  auto* watch = app.add_subcommand("watch", "Stream telemetry (mode, navigation state, filter estimates)");
  float watch_rate = 1.0f;
  int watch_count = 0;
  bool watch_all = false;
  watch->add_option("--rate-hz", watch_rate, "telemetry rate, Hz of board time (rins-emu hil: its clock, docs/host-tools.md)")->capture_default_str()->check(CLI::Range(0.01, 200.0));
  watch->add_option("--count", watch_count, "stop after N messages (0 = until interrupted)");
  watch->add_flag("--all", watch_all, "print all 34 estimates and sigmas");
  watch->callback([&] {
    LinkClient c = connect(g);
    int n = 0;
    c.on_telemetry = [&](const link::Telemetry& t) {
      if (watch_count > 0 && n >= watch_count) return;  // one read may carry several frames
      ++n;
      std::printf("t=%9.2f s %-12s cal %5.1f%%  att r/p/h %8.4f %8.4f %9.4f deg  v %7.4f %7.4f %7.4f m/s", t.t_s,
                  link::link_mode_name(t.mode), 100.0 * t.cal_progress, t.roll_deg, t.pitch_deg, t.heading_deg,
                  t.vel_enu_mps[0], t.vel_enu_mps[1], t.vel_enu_mps[2]);
      if (watch_all) {
        for (int i = 0; i < link::kNumParams; ++i)
          std::printf("\n    %-22s %12.5g +- %10.4g %s", imu_param_info(i).name, t.est[i], t.sigma[i], imu_param_info(i).unit);
      } else {
        std::printf("  gyro.bias %.4f %.4f %.4f deg/h", t.est[0], t.est[1], t.est[2]);
      }
      std::printf("\n");
      std::fflush(stdout);
    };
    c.set_telemetry_rate(watch_rate);
    const int silent_limit_ms = std::max(g.timeout_ms, static_cast<int>(3000.0 / watch_rate));
    int silent_ms = 0;
    while (watch_count == 0 || n < watch_count) {
      if (c.poll(100)) silent_ms = 0;
      else if ((silent_ms += 100) > silent_limit_ms)
        throw LinkError(LinkErrorKind::kTimeout, c.transport().describe() + ": telemetry stopped");
    }
    c.set_telemetry_rate(0.0f);
  });

  auto* cal = app.add_subcommand("calibrate", "Start the online self-calibration (alignment + rotation path)");
  bool cal_wait = false, cal_abort = false;
  cal->add_flag("--wait", cal_wait, "wait for the end, with a progress bar; non-zero exit if it fails");
  cal->add_flag("--abort", cal_abort, "abort a running calibration instead");
  cal->callback([&] {
    LinkClient c = connect(g);
    if (cal_abort) {
      c.abort_calibration();
      std::printf("calibration aborted\n");
      return;
    }
    try {
      c.start_calibration();
      std::fprintf(stderr, "calibration started\n");
    } catch (const LinkError& e) {
      // rins-emu hil: another client's calibration holds the board; --wait follows it to its end.
      if (e.kind != LinkErrorKind::kBusy || !cal_wait ||
          c.status().cal_state != static_cast<std::uint8_t>(link::CalState::kRunning))
        throw;
      std::fprintf(stderr, "%s; attaching\n", e.what());
    }
    if (!cal_wait) return;
    link::StatusInfo s;
    double last_print = -1.0;
    for (;;) {
      s = c.status();
      if (cal_finished(s.cal_state)) break;
      const double shown = std::floor(s.cal_progress * 1000.0);
      if (shown != last_print || isatty(STDERR_FILENO)) {
        if (isatty(STDERR_FILENO) || shown - last_print >= 50.0 || last_print < 0) {
          char extra[96];
          std::snprintf(extra, sizeof extra, "%6.0f/%-6.0f s  %s", s.cal_elapsed_s, s.cal_total_s,
                        link::link_mode_name(s.mode));
          progress_bar("calibrating", s.cal_progress, extra);
          last_print = shown;
        }
      }
      c.poll(200);
    }
    char extra[96];
    std::snprintf(extra, sizeof extra, "%6.0f/%-6.0f s  %s", s.cal_elapsed_s, s.cal_total_s, link::cal_state_name(s.cal_state));
    progress_bar("calibrating", s.cal_state == static_cast<std::uint8_t>(link::CalState::kDone) ? 1.0 : s.cal_progress, extra);
    std::fprintf(stderr, "\n");
    if (s.cal_state != static_cast<std::uint8_t>(link::CalState::kDone))
      throw std::runtime_error(std::string("calibration ended: ") + link::cal_state_name(s.cal_state));
  });

  auto* res = app.add_subcommand("results", "Fetch the calibration results");
  bool res_json = false;
  std::string res_out = "-";
  res->add_flag("--json", res_json, "print calibration.json (interfaces.md section 4)");
  res->add_option("--out", res_out, "write to FILE instead of stdout");
  res->callback([&] {
    LinkClient c = connect(g);
    const link::Results r = c.results();
    if (r.cal_state != static_cast<std::uint8_t>(link::CalState::kDone))
      throw std::runtime_error(std::string("no calibration results on the board (calibration ") +
                               link::cal_state_name(r.cal_state) + ")");
    if (nominal_start_untrusted(r)) std::fprintf(stderr, "rins results: warning: %s\n", kNominalStartWarning);
    if (res_json) {
      write_text(res_out, results_to_json(r).dump(2) + "\n");
      return;
    }
    std::string t;
    char line[160];
    for (int i = 0; i < link::kNumParams; ++i) {
      std::snprintf(line, sizeof line, "%-22s %14.6g +- %-12.4g %s\n", imu_param_info(i).name, r.params[i].value,
                    r.params[i].sigma, imu_param_info(i).unit);
      t += line;
    }
    std::snprintf(line, sizeof line, "alignment roll %.5f pitch %.5f heading %.5f deg\n", r.roll_deg.value,
                  r.pitch_deg.value, r.heading_deg.value);
    t += line;
    write_text(res_out, t);
  });

  auto* params = app.add_subcommand("params", "Read or write the board's parameter store");
  params->require_subcommand(1);
  auto* pget = params->add_subcommand("get", "Write the parameter store to FILE (JSON, '-' = stdout)");
  std::string pget_file, pset_file;
  pget->add_option("FILE", pget_file)->required();
  pget->callback([&] {
    LinkClient c = connect(g);
    write_text(pget_file, params_to_json(c.read_params()).dump(2) + "\n");
  });
  auto* pset = params->add_subcommand("set", "Write parameters from FILE (rins-params/1 or calibration.json); authenticated");
  pset->add_option("FILE", pset_file)->required()->check(CLI::ExistingFile);
  pset->callback([&] {
    const auto values = params_from_file(pset_file);
    LinkClient c = connect(g);
    c.write_params(values);
    const link::ParamValues back = c.read_params();
    // The board stores SI doubles: a value reads back exactly or within 1 ulp (a unit that is not a
    // power of two has no exact SI preimage for every value).
    for (const auto& [i, v] : values)
      if (std::fabs(back.value[i] - v) > std::fabs(std::nextafter(v, 2.0 * v) - v))
        throw std::runtime_error(std::string("parameter ") + imu_param_info(i).name + " reads back differently");
    std::printf("%zu parameters written and verified\n", values.size());
  });

  auto* flash = app.add_subcommand("flash", "Update the firmware with IMAGE (see mkimage); authenticated");
  std::string image;
  flash->add_option("IMAGE", image)->required()->check(CLI::ExistingFile);
  flash->callback([&] {
    const auto bytes = read_file_bytes(image);
    LinkClient c = connect(g);
    c.flash(bytes, [](std::size_t done, std::size_t total) {
      progress_bar("flashing", total ? static_cast<double>(done) / total : 1.0,
                   std::to_string(done) + "/" + std::to_string(total) + " bytes");
    });
    std::fprintf(stderr, "\nfirmware image accepted (SHA-256 and MAC verified by the board)\n");
  });

  auto* reboot = app.add_subcommand("reboot", "Reboot the board");
  reboot->callback([&] { connect(g).reboot(); });

  auto* step = app.add_subcommand("step", "rins-emu hil --clock lockstep: run the board N cycles (5 ms each), print its time");
  std::uint32_t step_cycles = 0;
  step->add_option("N", step_cycles, "200 Hz cycles to run")->required()->check(CLI::Range(1u, link::kEmuStepMax));
  step->callback([&] {
    LinkClient c = connect(g);
    link::EmuTime t;
    try {
      t = c.step(step_cycles);
    } catch (const LinkError& e) {
      if (e.kind != LinkErrorKind::kRefused) throw;
      throw LinkError(LinkErrorKind::kRefused, std::string(e.what()) + " (stepping needs rins-emu hil --clock lockstep)");
    }
    std::printf("board time %.3f s (cycle %llu)\n", t.t_s, static_cast<unsigned long long>(t.cycles));
  });

  auto* rec = app.add_subcommand("record", "Record the link traffic (telemetry) to FILE");
  std::string rec_file;
  float rec_rate = 10.0f, rec_duration = 0.0f;
  bool rec_csv = false;
  rec->add_option("FILE", rec_file)->required();
  rec->add_option("--rate-hz", rec_rate, "telemetry rate, Hz of board time (rins-emu hil: its clock, docs/host-tools.md)")->capture_default_str()->check(CLI::Range(0.01, 200.0));
  rec->add_option("--duration-s", rec_duration, "stop after this many seconds of wall time (0 = until the link ends)");
  rec->add_flag("--csv", rec_csv, "write telemetry as CSV instead of raw frames");
  rec->callback([&] {
    LinkClient c = connect(g);
    std::ofstream f(rec_file, std::ios::binary);
    if (!f) throw std::runtime_error(rec_file + ": cannot write");
    const auto t0 = std::chrono::steady_clock::now();
    std::size_t frames = 0;
    if (rec_csv) {
      f << telemetry_csv_header();
      c.on_telemetry = [&](const link::Telemetry& t) {
        ++frames;
        f << telemetry_csv_row(t);
      };
    } else {
      f.write(kCaptureMagic, sizeof kCaptureMagic);  // the capture format: link_capture.h
      c.on_frame = [&](const RawFrame&, const std::uint8_t* raw, std::size_t len) {
        ++frames;
        const std::uint64_t us = static_cast<std::uint64_t>(
            std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - t0).count());
        std::uint8_t hdr[kCaptureRecordHeaderBytes];
        encode_capture_record_header(us, static_cast<std::uint32_t>(len), hdr);
        f.write(reinterpret_cast<const char*>(hdr), sizeof hdr);
        f.write(reinterpret_cast<const char*>(raw), static_cast<std::streamsize>(len));
      };
    }
    c.set_telemetry_rate(rec_rate);
    try {
      while (rec_duration <= 0.0f ||
             std::chrono::steady_clock::now() - t0 < std::chrono::duration<double>(rec_duration))
        c.poll(100);
      c.on_frame = nullptr;
      c.set_telemetry_rate(0.0f);
    } catch (const LinkError& e) {
      if (e.kind != LinkErrorKind::kDeviceLost || rec_duration > 0.0f) throw;
    }
    std::fprintf(stderr, "recorded %zu frames to %s\n", frames, rec_file.c_str());
  });

  auto* mk = app.add_subcommand("mkimage", "Wrap a firmware binary into a flashable image (64-byte header with the "
                                           "SHA-256, body, MAC under --key)");
  std::string mk_in, mk_out, mk_version = "0.1.0";
  std::uint32_t mk_target = 1;
  mk->add_option("BINARY", mk_in)->required()->check(CLI::ExistingFile);
  mk->add_option("--out", mk_out, "image file to write")->required();
  mk->add_option("--version", mk_version, "firmware version MAJOR.MINOR.PATCH")->capture_default_str();
  mk->add_option("--target", mk_target, "board type id the image is built for")->capture_default_str();
  mk->callback([&] {
    const Key key = global_key(g);
    if (g.key_file.empty()) print_warning(dev_key_warning());
    const auto body = read_file_bytes(mk_in);
    if (body.empty() || body.size() > 0xFFFFFFFFu) throw InputError(mk_in + ": empty or too large for an image");
    link::ImageHeader h;
    h.image_bytes = static_cast<std::uint32_t>(body.size());
    h.fw_version = parse_version(mk_version);
    h.target_id = mk_target;
    link::Sha256::hash(body.data(), body.size(), h.digest);
    std::uint8_t hdr[link::kImageFileHeaderBytes];
    link::encode_image_file_header(h, hdr);
    std::ofstream f(mk_out, std::ios::binary);
    if (!f) throw std::runtime_error(mk_out + ": cannot write");
    f.write(reinterpret_cast<const char*>(hdr), sizeof hdr);
    f.write(reinterpret_cast<const char*>(body.data()), static_cast<std::streamsize>(body.size()));
    const std::vector<std::uint8_t> tag = image_tag(key, h, body.data());
    f.write(reinterpret_cast<const char*>(tag.data()), static_cast<std::streamsize>(tag.size()));
    if (!f.flush()) throw std::runtime_error(mk_out + ": cannot write");
    std::printf("%s: %zu bytes, version %s, target %u, MAC under %s\n", mk_out.c_str(), body.size(), mk_version.c_str(),
                mk_target, g.key_file.empty() ? "the development key" : g.key_file.c_str());
  });

  auto* kg = app.add_subcommand("keygen", "Write a new random board key (32 bytes, hex) to FILE, mode 0600");
  std::string kg_out;
  kg->add_option("--out", kg_out, "key file to create (never overwritten)")->required();
  kg->callback([&] { keygen(kg_out); });

  auto* key = app.add_subcommand("key", "The board's link key");
  key->require_subcommand(1);
  auto* kset = key->add_subcommand("set", "Store a new key in the board's flash (KEY_SET, authenticated with --key, "
                                          "the key in force); the old key is refused from then on");
  std::string kset_file;
  kset->add_option("--key-file", kset_file, "the new key (rins keygen --out FILE)")->required()->check(CLI::ExistingFile);
  kset->callback([&] {
    const Key nk = load_key_file(kset_file);
    if (link::is_development_key(nk.data(), nk.size()))
      throw LinkError(LinkErrorKind::kUsage, kset_file + ": is the public development key; give the board a key of its own");
    LinkClient c = connect(g);
    c.set_key(nk);
    std::printf("board key replaced by %s (stored in the board's flash, key check %08x); sign with --key %s from now on\n",
                kset_file.c_str(), link::key_check(nk.data(), nk.size()), kset_file.c_str());
  });

  auto* rep = app.add_subcommand("report", "Calibration report (table + convergence plots, HTML) from DIR");
  ReportOptions ro;
  rep->add_option("DIR", ro.dir, "directory with calibration.json [truth.json] [convergence.csv]")
      ->required()
      ->check(CLI::ExistingDirectory);
  rep->add_option("--out", ro.out_html, "HTML file (default DIR/report.html); PNGs go next to it in report_png/");
  rep->callback([&] {
    const ReportSummary s = write_report(ro);
    std::printf("%s: %zu plots, %d pass%s, %d of 34 parameters and %d of 3 lever sums outside 3 sigma\n",
                s.html_path.c_str(), s.png_paths.size(), s.passes, s.passes == 1 ? "" : "es", s.outside_3sigma,
                s.derived_outside_3sigma);
  });

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help
    std::fprintf(stderr, "rins: error: %s (see --help)\n", e.what());
    return 2;
  } catch (const InputError& e) {
    std::fprintf(stderr, "rins: error: %s\n", e.what());
    return 2;
  } catch (const LinkError& e) {
    std::fprintf(stderr, "\nrins: %s: %s\n" + (isatty(STDERR_FILENO) ? 0 : 1),
                 e.kind == LinkErrorKind::kUsage ? "error" : "failure", e.what());
    return e.kind == LinkErrorKind::kUsage ? 2 : (e.kind == LinkErrorKind::kBusy ? 3 : 1);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rins: failure: %s\n", e.what());
    return 1;
  }
  return 0;
}
