// A LinkHandler that records what the server asked of it, for link and host tests.
#pragma once

#include <cstring>
#include <vector>

#include "link/server.h"

namespace rins::link::test {

struct FakeHandler final : LinkHandler {
  StatusInfo status;
  Telemetry telem;
  Results results;
  ParamValues params;
  std::uint64_t counter = 0;
  int cal_starts = 0, cal_aborts = 0, reboots = 0, param_writes = 0, commits = 0;
  std::vector<std::uint8_t> flash;  // staged image
  ImageHeader committed;
  std::uint8_t committed_tag[kImageTagBytes] = {};
  bool persist_ok = true;  // store_auth_counter result
  std::uint32_t target_id = 7;

  void fill_status(StatusInfo* s) override { *s = status; }
  void fill_telemetry(Telemetry* t) override { *t = telem; }
  AckCode start_calibration() override {
    if (status.cal_state == static_cast<std::uint8_t>(CalState::kRunning)) return AckCode::kWrongState;
    ++cal_starts;
    status.cal_state = static_cast<std::uint8_t>(CalState::kRunning);
    return AckCode::kOk;
  }
  AckCode abort_calibration() override {
    ++cal_aborts;
    status.cal_state = static_cast<std::uint8_t>(CalState::kAborted);
    return AckCode::kOk;
  }
  AckCode reboot() override {
    ++reboots;
    return AckCode::kOk;
  }
  void fill_results(Results* r) override { *r = results; }
  void read_params(ParamValues* p) override { *p = params; }
  AckCode write_params(const ParamWrite& w, std::uint32_t* detail) override {
    *detail = 0;
    ++param_writes;
    for (int i = 0; i < w.count; ++i) params.value[w.index[i]] = w.value[i];
    return AckCode::kOk;
  }
  AckCode fw_begin(const ImageHeader& h) override {
    if (h.target_id != target_id) return AckCode::kRejected;
    flash.assign(h.image_bytes, 0xFF);
    return AckCode::kOk;
  }
  AckCode fw_write(std::uint32_t offset, const std::uint8_t* data, std::size_t n) override {
    if (offset + n > flash.size()) return AckCode::kRejected;
    std::memcpy(flash.data() + offset, data, n);
    return AckCode::kOk;
  }
  AckCode fw_commit(const ImageHeader& h, const std::uint8_t tag[kImageTagBytes]) override {
    ++commits;
    committed = h;
    std::memcpy(committed_tag, tag, kImageTagBytes);
    return AckCode::kOk;
  }
  std::vector<std::uint8_t> key_set;  // the last key KEY_SET handed over
  AckCode set_key(const std::uint8_t* key, std::size_t key_len) override {
    key_set.assign(key, key + key_len);
    return AckCode::kOk;
  }
  std::uint64_t load_auth_counter() override { return counter; }
  bool store_auth_counter(std::uint64_t c) override {
    counter = c;
    return persist_ok;
  }
};

}  // namespace rins::link::test
