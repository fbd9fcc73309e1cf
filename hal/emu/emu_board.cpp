#include "hal_emu/emu_board.h"

namespace rins::hal_emu {

// The hal:: interface implementations, all forwarding into the board.
class EmuBoard::Impl final : public hal::FpgaEmif,
                             public hal::CycleInterrupt,
                             public hal::CycleCounter,
                             public hal::Flash,
                             public hal::Watchdog,
                             public hal::Cpu {
 public:
  explicit Impl(EmuBoard& b) : b_(b), uart_(b), link_(b) {}
  // FpgaEmif
  // One EMIF read: an injected ISR stall first, then the access time, then the FPGA's answer.
  std::uint16_t word(std::uint16_t addr) {
    if (b_.in_isr_ && b_.stall_due_ns_ > 0) {
      const std::uint64_t s = b_.stall_due_ns_;
      b_.stall_due_ns_ = 0;
      b_.charge(s);
    }
    b_.charge(addr >= hal::fpga::kRegWindow ? b_.cfg_.emif_access_ns : b_.cfg_.reg_access_ns);
    return b_.fpga_.read16(addr);
  }
  std::uint16_t read16(std::uint16_t addr) override { return word(addr); }
  // The same accesses as n read16 calls, without the interface call per word. Inside the read
  // window with no stall due and no board event before the last word's access time, nothing can
  // change between the words: all n at once, the clock advanced by their access times.
  void read_words16(std::uint16_t first, std::uint16_t* out, std::uint16_t n) override {
    const std::uint64_t t_end = b_.clock_.now_ns() + static_cast<std::uint64_t>(n) * b_.cfg_.emif_access_ns;
    if (first >= hal::fpga::kRegWindow && first + n <= hal::fpga::kRegWindow + hal::fpga::kWindowWords &&
        !(b_.in_isr_ && b_.stall_due_ns_ > 0) && t_end < b_.clock_.next_event_ns()) {
      b_.clock_.run_until(t_end);
      b_.fpga_.read_window(first - hal::fpga::kRegWindow, out, n);
      return;
    }
    for (std::uint16_t i = 0; i < n; ++i) out[i] = word(static_cast<std::uint16_t>(first + i));
  }
  void write16(std::uint16_t addr, std::uint16_t v) override {
    b_.charge(b_.cfg_.reg_access_ns);
    b_.fpga_.write16(addr, v);
  }
  // CycleInterrupt
  bool attach(hal::IrqHandler h, void* ctx) override {
    b_.handler_ = h;
    b_.handler_ctx_ = ctx;
    return h != nullptr;
  }
  void enable() override { b_.irq_enabled_ = true; }
  void disable() override { b_.irq_enabled_ = false; }
  // CycleCounter
  std::uint32_t cycles() override {
    const unsigned __int128 c = static_cast<unsigned __int128>(b_.clock_.now_ns()) * b_.cfg_.cpu_hz / 1'000'000'000u;
    return static_cast<std::uint32_t>(c);
  }
  std::uint32_t cycles_per_second() override { return b_.cfg_.cpu_hz; }
  std::uint64_t uptime_us() override { return b_.clock_.now_ns() / 1000u; }
  // Flash
  std::uint32_t sector_size() override { return b_.flash_.sector_size(); }
  std::uint32_t sector_count() override { return b_.flash_.sector_count(); }
  std::uint32_t max_program_bytes() override { return b_.flash_.max_program_bytes(); }
  hal::FlashStatus erase_sector(std::uint32_t s) override { return b_.flash_.erase_sector(s); }
  hal::FlashStatus program(std::uint32_t a, const std::uint8_t* d, std::uint32_t n) override {
    return b_.flash_.program(a, d, n);
  }
  hal::FlashStatus read(std::uint32_t a, std::uint8_t* o, std::uint32_t n) override { return b_.flash_.read(a, o, n); }
  // Watchdog
  void start(std::uint32_t timeout_ms) override {
    b_.wdt_running_ = true;
    b_.wdt_timeout_ns_ = static_cast<std::uint64_t>(timeout_ms) * 1'000'000u;
    kick();
  }
  void kick() override {
    if (!b_.wdt_running_) return;
    const std::uint64_t gen = ++b_.wdt_generation_;
    b_.wdt_deadline_ns_ = b_.clock_.now_ns() + b_.wdt_timeout_ns_;
    EmuBoard* bp = &b_;
    b_.clock_.schedule_at(b_.wdt_deadline_ns_, [bp, gen]() {
      if (bp->wdt_running_ && bp->wdt_generation_ == gen) {
        ++bp->c_.watchdog_resets;
        bp->wdt_caused_reset_ = true;
        bp->shut_down_ = true;
      }
    });
  }
  bool caused_last_reset() override { return b_.wdt_caused_reset_; }
  // Cpu
  bool wait_for_interrupt() override {
    const std::uint64_t runs = b_.c_.isr_runs;
    while (!b_.shut_down_) {
      if (!b_.clock_.run_next()) return false;
      if (b_.c_.isr_runs != runs) return !b_.shut_down_;
    }
    return false;
  }
  void irq_lock() override { b_.irq_locked_ = true; }
  void irq_unlock() override {
    b_.irq_locked_ = false;
    if (b_.irq_pending_) b_.dispatch_irq();
  }

  class Uart final : public hal::ByteStream {
   public:
    explicit Uart(EmuBoard& b) : b_(b) {}
    std::size_t write(const std::uint8_t* d, std::size_t n) override {
      std::size_t k = 0;
      while (k < n && b_.uart_tx_.size() < b_.cfg_.uart_tx_fifo) b_.uart_tx_.push_back(d[k++]);
      b_.c_.uart_tx_refused += n - k;
      b_.charge(100u * k);
      b_.uart_tx_kick();
      return k;
    }
    std::size_t read(std::uint8_t* out, std::size_t max) override {
      std::size_t k = 0;
      while (k < max && !b_.uart_rx_.empty()) {
        out[k++] = b_.uart_rx_.front();
        b_.uart_rx_.pop_front();
      }
      b_.charge(50u * k);
      return k;
    }
    std::uint32_t take_rx_errors() override {
      const std::uint32_t e = b_.uart_rx_errors_;
      b_.uart_rx_errors_ = 0;
      return e;
    }

   private:
    EmuBoard& b_;
  };
  class Link final : public hal::ByteStream {
   public:
    explicit Link(EmuBoard& b) : b_(b) {}
    std::size_t write(const std::uint8_t* d, std::size_t n) override {
      for (std::size_t i = 0; i < n; ++i) b_.host_rx_.push_back(d[i]);
      return n;
    }
    std::size_t read(std::uint8_t* out, std::size_t max) override {
      std::size_t k = 0;
      while (k < max && !b_.host_tx_.empty()) {
        out[k++] = b_.host_tx_.front();
        b_.host_tx_.pop_front();
      }
      return k;
    }
    std::uint32_t take_rx_errors() override { return 0; }

   private:
    EmuBoard& b_;
  };

  EmuBoard& b_;
  Uart uart_;
  Link link_;
};

EmuBoard::EmuBoard(const BoardConfig& cfg)
    : cfg_(cfg), fpga_(cfg.fifo_depth), flash_(cfg.flash_sector_size, cfg.flash_sectors, cfg.flash_page) {
  motion_ = std::make_unique<MotionController>(clock_, cfg_.motion, nullptr);
  impl_ = std::make_unique<Impl>(*this);
  hal_.reset(new hal::Board{*impl_, *impl_, *impl_, impl_->uart_, impl_->link_, *impl_, *impl_, *impl_});
  flash_.set_time_hook([](void* ctx, std::uint64_t ns) { static_cast<EmuBoard*>(ctx)->charge(ns); }, this);
  motion_->set_encoder_source([this](double* o, double* i) {
    if (!fpga_.have_last_frame()) return false;
    const FpgaFrame& f = fpga_.last_frame();
    auto rad = [](std::uint32_t e) {
      const double s = e >= 0x80000000u ? static_cast<double>(e) - 4294967296.0 : static_cast<double>(e);
      return s * (6.283185307179586476925 / 4294967296.0);
    };
    *o = rad(f.enc_outer);
    *i = rad(f.enc_inner);
    return true;
  });
  motion_->set_reply_sink([this](const std::uint8_t* d, std::size_t n) { reply_to_dsp(d, n); });
}

EmuBoard::~EmuBoard() = default;

void EmuBoard::set_motion_sink(MotionSink* sink) {
  auto enc = [this](double* o, double* i) {
    if (!fpga_.have_last_frame()) return false;
    const FpgaFrame& f = fpga_.last_frame();
    auto rad = [](std::uint32_t e) {
      const double s = e >= 0x80000000u ? static_cast<double>(e) - 4294967296.0 : static_cast<double>(e);
      return s * (6.283185307179586476925 / 4294967296.0);
    };
    *o = rad(f.enc_outer);
    *i = rad(f.enc_inner);
    return true;
  };
  motion_ = std::make_unique<MotionController>(clock_, cfg_.motion, sink);
  motion_->set_encoder_source(enc);
  motion_->set_reply_sink([this](const std::uint8_t* d, std::size_t n) { reply_to_dsp(d, n); });
}

void EmuBoard::start() {
  if (started_) return;
  started_ = true;
  clock_.schedule_timer_at(cfg_.latch_period_ns, &EmuBoard::latch_trampoline, this);
  for (const auto& g : faults_.uart_garbage) {
    const std::vector<std::uint8_t> bytes = g.second;
    clock_.schedule_at(g.first, [this, bytes]() { reply_to_dsp(bytes.data(), bytes.size()); });
  }
  if (faults_.power_cut_ns != UINT64_MAX)
    clock_.schedule_at(faults_.power_cut_ns, [this]() {
      shut_down_ = true;
      flash_.cut_power_at_operation(0, 1);  // anything still running is cut; later ops fail
    });
}

void EmuBoard::stop_at(std::uint64_t t_ns) {
  stop_ns_ = t_ns;
  clock_.schedule_at(t_ns, [this]() { shut_down_ = true; });
}

void EmuBoard::latch_trampoline(void* self) { static_cast<EmuBoard*>(self)->on_latch(); }

void EmuBoard::on_latch() {
  if (shut_down_) return;
  const bool more = fpga_.latch();
  ++latch_index_;
  if (latch_index_ % static_cast<std::uint64_t>(cfg_.frames_per_cycle) == 0u)
    clock_.schedule_in(cfg_.edge_delay_ns, [this]() { on_edge(); });
  if (more) clock_.schedule_timer_in(cfg_.latch_period_ns, &EmuBoard::latch_trampoline, this);
  else shut_down_ = shut_down_ || fpga_.level() == 0;  // source exhausted and drained
  if (!more) {
    // Keep edges coming until the FIFO is drained by the firmware, then shut down.
    clock_.schedule_in(cfg_.latch_period_ns * static_cast<std::uint64_t>(cfg_.frames_per_cycle), [this]() {
      if (fpga_.level() == 0) shut_down_ = true;
      else on_edge();
    });
  }
}

void EmuBoard::on_edge() {
  if (shut_down_) return;
  const std::uint64_t k = edge_index_++;
  ++c_.edges;
  if (faults_.lost_edges.count(k)) {
    ++c_.edges_lost_fault;
    return;
  }
  if (irq_pending_) {
    ++c_.edges_lost_pending;
    return;
  }
  irq_pending_ = true;
  current_edge_ = k;
  dispatch_irq();
}

void EmuBoard::dispatch_irq() {
  // Back-to-back: an edge latched while the ISR ran is serviced right after it.
  while (irq_pending_ && irq_enabled_ && !irq_locked_ && !in_isr_ && handler_ != nullptr && !shut_down_) {
    irq_pending_ = false;
    in_isr_ = true;
    auto it = faults_.isr_stall_ns.find(current_edge_);
    stall_due_ns_ = it != faults_.isr_stall_ns.end() ? it->second : 0;
    const std::uint64_t t0 = clock_.now_ns();
    ++c_.isr_runs;
    handler_(handler_ctx_);
    stall_due_ns_ = 0;
    in_isr_ = false;
    const std::uint64_t d = clock_.now_ns() - t0;
    if (d > c_.max_isr_ns) c_.max_isr_ns = d;
  }
}

void EmuBoard::charge_events(std::uint64_t target) {
  while (clock_.next_event_ns() <= target) clock_.run_next();
  clock_.run_until(target);
}

void EmuBoard::uart_tx_kick() {
  if (uart_tx_busy_ || uart_tx_.empty()) return;
  uart_tx_busy_ = true;
  const std::uint64_t byte_ns = 10ull * 1'000'000'000ull / cfg_.uart_baud;
  clock_.schedule_in(byte_ns, [this]() {
    const std::uint8_t b = uart_tx_.front();
    uart_tx_.pop_front();
    ++c_.uart_tx_bytes;
    uart_tx_busy_ = false;
    motion_->on_byte(b);
    uart_tx_kick();
  });
}

void EmuBoard::reply_to_dsp(const std::uint8_t* data, std::size_t len) {
  const std::uint64_t byte_ns = 10ull * 1'000'000'000ull / cfg_.uart_baud;
  std::uint64_t t = clock_.now_ns() > uart_line_free_ns_ ? clock_.now_ns() : uart_line_free_ns_;
  for (std::size_t i = 0; i < len; ++i) {
    t += byte_ns;
    const std::uint8_t b = data[i];
    clock_.schedule_at(t, [this, b]() { uart_deliver_rx(b); });
  }
  uart_line_free_ns_ = t;
}

void EmuBoard::uart_deliver_rx(std::uint8_t b) {
  ++c_.uart_rx_bytes;
  const std::uint64_t now = clock_.now_ns();
  if (now >= faults_.uart_rx_drop_from_ns && now < faults_.uart_rx_drop_to_ns) {
    ++c_.uart_rx_dropped;
    return;
  }
  if (uart_rx_.size() >= cfg_.uart_rx_fifo) {
    ++c_.uart_rx_overruns;
    ++uart_rx_errors_;
    return;
  }
  uart_rx_.push_back(b);
}

void EmuBoard::host_send(const std::uint8_t* data, std::size_t len) {
  for (std::size_t i = 0; i < len; ++i) host_tx_.push_back(data[i]);
}

std::vector<std::uint8_t> EmuBoard::host_receive() {
  std::vector<std::uint8_t> v(host_rx_.begin(), host_rx_.end());
  host_rx_.clear();
  return v;
}

}  // namespace rins::hal_emu
