// Calibration results -> the firmware's parameter store (firmware/app/param_store.h) in a flash image
// file, for `rins-emu calibrate --flash FILE` (docs/calibration-results.md "Storing the results").
// The image has the geometry of the emulated board `rins-emu run` boots (hal_emu::BoardConfig
// defaults: 64 sectors of 4096 bytes, 256-byte pages; the store uses sectors 0 and 1; an image of
// the first 16-sector board is extended with erased sectors), so the same
// FILE is interchangeable between the two commands. Header-only, used by cmd_calibrate.cpp and
// tests/app/calibrate_store_test.cpp (power cuts at every flash operation of this save path).
#pragma once

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include "app/compensation.h"
#include "app/param_store.h"
#include "commands.h"
#include "common/imu_params.h"
#include "hal_emu/emu_board.h"
#include "hal_emu/emu_flash.h"

namespace rins::emu::paramflash {

// Flash geometry of the emulated board (the same constructor arguments EmuBoard uses).
inline hal_emu::EmuFlash make_board_flash() {
  const hal_emu::BoardConfig bc;
  return hal_emu::EmuFlash(bc.flash_sector_size, bc.flash_sectors, bc.flash_page);
}

inline const char* store_status_name(app::StoreStatus s) {
  switch (s) {
    case app::StoreStatus::kOk: return "ok";
    case app::StoreStatus::kEmpty: return "empty";
    case app::StoreStatus::kFlashError: return "flash error";
    case app::StoreStatus::kPowerLost: return "power lost";
    case app::StoreStatus::kBadGeometry: return "bad geometry";
  }
  return "?";
}

// Checks FILE before any work is done: if it exists it must be a readable regular file of exactly
// the board's flash size, and it is loaded into `fl` (returns true). Absent: `fl` stays erased
// (returns false); its directory must exist so the image can be written at the end.
// Throws cli::InputError with one line naming FILE otherwise.
inline bool load_flash_file(const std::string& path, hal_emu::EmuFlash& fl) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec && ec != std::errc::no_such_file_or_directory)
    throw cli::InputError("--flash " + path + ": cannot access (" + ec.message() + ")");
  if (!fs::exists(st)) {
    const fs::path dir = fs::path(path).parent_path();
    if (!dir.empty() && !fs::is_directory(dir, ec))
      throw cli::InputError("--flash " + path + ": directory " + dir.string() + " does not exist");
    return false;
  }
  if (!fs::is_regular_file(st)) throw cli::InputError("--flash " + path + ": not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw cli::InputError("--flash " + path + ": cannot open for reading");
  std::vector<std::uint8_t> img((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw cli::InputError("--flash " + path + ": read error");
  const std::size_t v1 = static_cast<std::size_t>(hal_emu::kFlashSectorsV1) * fl.sector_size();
  if (img.size() == v1 && v1 < fl.raw().size()) img.resize(fl.raw().size(), 0xFF);  // first layout: extend
  if (!fl.load_image(img))
    throw cli::InputError("--flash " + path + ": size " + std::to_string(img.size()) +
                          " bytes is not the board's flash size " + std::to_string(fl.raw().size()) + " bytes");
  return true;
}

// Writes the image to PATH.tmp and renames it over PATH: a crash while writing leaves the old file.
inline void write_flash_file(const std::string& path, const hal_emu::EmuFlash& fl) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream o(tmp, std::ios::binary | std::ios::trunc);
    if (!o) throw std::runtime_error("--flash " + path + ": cannot write " + tmp);
    o.write(reinterpret_cast<const char*>(fl.raw().data()), static_cast<std::streamsize>(fl.raw().size()));
    o.flush();
    if (!o) {
      std::remove(tmp.c_str());
      throw std::runtime_error("--flash " + path + ": write failed");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw std::runtime_error("--flash " + path + ": cannot replace (" + ec.message() + ")");
  }
}

struct StoreOutcome {
  app::StoredParams stored;        // the set as read back from the flash (what the firmware boots with)
  int valid_copies = 0;            // after the save: 1 (first save) or 2 (previous set kept)
  bool had_previous = false;       // a valid set was in the store before
  std::uint32_t previous_seq = 0;  // its sequence number
};

// Saves `estimate` (forward sense, SI) as the newest set of the store on `fl` (loaded with
// load_flash_file first), reads it back with a fresh ParamStore as the firmware does at boot, and
// then writes the image to `path`. Meta: estimate_time_s = end of the data (scenario time), duration_s
// = the rotation-path time with the filter (as app::Firmware records it), source = 1 (online
// self-calibration), run_count = previous + 1. Throws std::runtime_error when the firmware would
// refuse the set (app::Compensation::set), the store save fails (flash error, power lost) or the read
// back differs; `path` is then not touched.
inline StoreOutcome store_to_flash_file(const std::string& path, hal_emu::EmuFlash& fl, const ImuParams& estimate,
                                        double estimate_time_s, double duration_s) {
  app::Compensation check;
  if (!check.set(estimate))
    throw std::runtime_error("--flash " + path + ": estimates not stored: the firmware's compensation would refuse "
                             "them (non-finite value or I + S not invertible)");
  StoreOutcome out;
  app::StoredParams prev;
  {
    app::ParamStore probe(fl);
    const app::StoreStatus st = probe.load(&prev);
    if (st != app::StoreStatus::kOk && st != app::StoreStatus::kEmpty)
      throw std::runtime_error("--flash " + path + ": parameter store unreadable (" + store_status_name(st) + ")");
    out.had_previous = st == app::StoreStatus::kOk;
    out.previous_seq = out.had_previous ? prev.seq : 0u;
  }
  app::ParamMeta meta;
  meta.estimate_time_s = estimate_time_s;
  meta.duration_s = duration_s;
  meta.source = 1;
  meta.run_count = out.had_previous ? prev.meta.run_count + 1u : 1u;
  app::ParamStore store(fl);
  const app::StoreStatus st = store.save(estimate, meta);
  if (st != app::StoreStatus::kOk)
    throw std::runtime_error("--flash " + path + ": parameter store save failed (" + store_status_name(st) +
                             "); file not written");
  app::ParamStore fresh(fl);  // as the firmware at boot
  if (fresh.load(&out.stored) != app::StoreStatus::kOk ||
      (out.had_previous && out.stored.seq != out.previous_seq + 1u))
    throw std::runtime_error("--flash " + path + ": stored set not found on read-back; file not written");
  for (int i = 0; i < kNumImuParams; ++i)
    if (imu_param_si(out.stored.params, i) != imu_param_si(estimate, i))
      throw std::runtime_error("--flash " + path + ": read-back differs at " + imu_param_info(i).name +
                               "; file not written");
  out.valid_copies = fresh.valid_copies();
  write_flash_file(path, fl);
  return out;
}

}  // namespace rins::emu::paramflash
