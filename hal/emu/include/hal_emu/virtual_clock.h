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
    update_next();
  }
  void schedule_in(std::uint64_t dt_ns, Fn fn) { schedule_at(now_ns_ + dt_ns, std::move(fn)); }
  // The timer slot: one event beside the queue for the most frequent one (the 4 kHz latch), with the
  // same ordering rules and no allocation. The slot must be free (its event has run).
  using TimerFn = void (*)(void* ctx);
  void schedule_timer_at(std::uint64_t t_ns, TimerFn fn, void* ctx) {
    if (t_ns < now_ns_) t_ns = now_ns_;
    timer_ = Timer{t_ns, order_++, fn, ctx};
    timer_set_ = true;
    update_next();
  }
  void schedule_timer_in(std::uint64_t dt_ns, TimerFn fn, void* ctx) { schedule_timer_at(now_ns_ + dt_ns, fn, ctx); }
  bool empty() const { return q_.empty() && !timer_set_; }
  std::uint64_t next_event_ns() const { return next_ns_; }
  // Jumps to the next event and runs it (and nothing else). False when no event is pending.
  bool run_next() {
    if (timer_set_ && (q_.empty() || timer_.t_ns < q_.top().t_ns ||
                       (timer_.t_ns == q_.top().t_ns && timer_.order < q_.top().order))) {
      const Timer t = timer_;
      timer_set_ = false;
      update_next();
      now_ns_ = t.t_ns;
      t.fn(t.ctx);
      return true;
    }
    if (q_.empty()) return false;
    Event e = q_.top();
    q_.pop();
    update_next();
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
  void update_next() {
    next_ns_ = q_.empty() ? UINT64_MAX : q_.top().t_ns;
    if (timer_set_ && timer_.t_ns < next_ns_) next_ns_ = timer_.t_ns;
  }
  struct Timer {
    std::uint64_t t_ns;
    std::uint64_t order;
    TimerFn fn;
    void* ctx;
  };
  Timer timer_{};
  bool timer_set_ = false;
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
