// One virtual clock for the whole emulated board (Zephyr native_sim style): hardware events are
// scheduled at virtual times (ns) and the clock jumps from event to event; nothing reads the PC clock.
// Events at equal times run in the order they were scheduled.
#pragma once

#include <cstdint>
#include <functional>
#include <queue>
#include <vector>

namespace rins::hal_emu {

class VirtualClock {
 public:
  using Fn = std::function<void()>;
  std::uint64_t now_ns() const { return now_ns_; }
  double now_s() const { return static_cast<double>(now_ns_) * 1e-9; }
  // Schedules fn at t_ns (clamped to now: the past cannot be scheduled).
  void schedule_at(std::uint64_t t_ns, Fn fn) {
    if (t_ns < now_ns_) t_ns = now_ns_;
    q_.push(Event{t_ns, order_++, std::move(fn)});
    next_ns_ = q_.top().t_ns;
  }
  void schedule_in(std::uint64_t dt_ns, Fn fn) { schedule_at(now_ns_ + dt_ns, std::move(fn)); }
  bool empty() const { return q_.empty(); }
  std::uint64_t next_event_ns() const { return next_ns_; }
  // Jumps to the next event and runs it (and nothing else). False when no event is pending.
  bool run_next() {
    if (q_.empty()) return false;
    Event e = q_.top();
    q_.pop();
    next_ns_ = q_.empty() ? UINT64_MAX : q_.top().t_ns;
    now_ns_ = e.t_ns;
    e.fn();
    return true;
  }
  // Runs every event with time <= t_ns, then sets now = t_ns (time only moves forward).
  void run_until(std::uint64_t t_ns) {
    while (next_ns_ <= t_ns) run_next();
    if (t_ns > now_ns_) now_ns_ = t_ns;
  }
  std::uint64_t events_run() const { return order_; }

 private:
  struct Event {
    std::uint64_t t_ns;
    std::uint64_t order;
    Fn fn;
  };
  struct Later {
    bool operator()(const Event& a, const Event& b) const {
      return a.t_ns != b.t_ns ? a.t_ns > b.t_ns : a.order > b.order;
    }
  };
  std::priority_queue<Event, std::vector<Event>, Later> q_;
  std::uint64_t now_ns_ = 0;
  std::uint64_t order_ = 0;
  std::uint64_t next_ns_ = UINT64_MAX;  // time of the earliest pending event (UINT64_MAX: none)
};

}  // namespace rins::hal_emu
