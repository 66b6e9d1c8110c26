#include "core/cycle/cycle_records.hpp"

#include <cstring>

namespace flexarm::cycle_records {
namespace {

template <class T>
Word word(T v) {
  static_assert(sizeof(T) == sizeof(Word), "a word is 8 bytes");
  Word w;
  std::memcpy(&w, &v, sizeof w);
  return w;
}
Word word(bool v) { return v ? 1u : 0u; }
Word word(int v) { return word(static_cast<std::int64_t>(v)); }

template <class T>
T as(Word w) {
  static_assert(sizeof(T) == sizeof(Word), "a word is 8 bytes");
  T v;
  std::memcpy(&v, &w, sizeof v);
  return v;
}

// An enumerator from its word, false if it is beyond `last`.
template <class E>
bool enumerator(Word w, E last, E& e) {
  if (w > static_cast<Word>(last)) return false;
  e = static_cast<E>(w);
  return true;
}

// A writer and a reader that walk a record word by word, in the same order.
struct Put {
  Word* w;
  std::size_t i;
  template <class T> void operator()(T v) { w[i++] = word(v); }
  template <int N> void vec(const Eigen::Matrix<double, N, 1>& v) {
    for (int j = 0; j < N; ++j) w[i++] = word(v[j]);
  }
};
struct Get {
  const Word* w;
  std::size_t i;
  Word next() { return w[i++]; }
  double f64() { return as<double>(next()); }
  std::int64_t i64() { return as<std::int64_t>(next()); }
  template <int N> void vec(Eigen::Matrix<double, N, 1>& v) {
    for (int j = 0; j < N; ++j) v[j] = f64();
  }
};

void put_command(Put& p, const ActuatorCommand& c) {
  p(c.tick);
  p(c.t_s);
  for (double v : c.tau_Nm) p(v);
  for (double v : c.fm_N) p(v);
  p(c.uj_N);
  p(static_cast<std::int64_t>(c.mode));
}
bool get_command(Get& g, ActuatorCommand& c) {
  c.tick = g.i64();
  c.t_s = g.f64();
  for (double& v : c.tau_Nm) v = g.f64();
  for (double& v : c.fm_N) v = g.f64();
  c.uj_N = g.f64();
  return enumerator(g.next(), ActuatorMode::kSafe, c.mode);
}

// The counters of a stats struct in its visit_fields order. Decoding writes through the
// visitor's const references: the struct itself is not const.
template <class S>
void put_stats(Put& p, const S& s) {
  s.visit_fields([&p](const char*, const std::int64_t& v) { p(v); });
}
template <class S>
void get_stats(Get& g, S& s) {
  s.visit_fields([&g](const char*, const std::int64_t& v) { const_cast<std::int64_t&>(v) = g.i64(); });
}

// The telemetry record's vectors in the record's order.
template <class T>
struct Vectors {
  T* v[9];
  T* const* begin() const { return v; }
  T* const* end() const { return v + 9; }
};
Vectors<const Vec3> telemetry_vectors(const ControllerTelemetry& t) {
  return {{&t.xc, &t.xc_des, &t.err, &t.err_dot, &t.s, &t.u1, &t.f1_hat, &t.tau_tracking, &t.tau_avsc}};
}
Vectors<Vec3> telemetry_vectors(ControllerTelemetry& t) {
  return {{&t.xc, &t.xc_des, &t.err, &t.err_dot, &t.s, &t.u1, &t.f1_hat, &t.tau_tracking, &t.tau_avsc}};
}

}  // namespace

void encode_policy(const SafetyPolicy& p, Word (&w)[kPolicyWords]) {
  Put put{w, 0};
  put(kPolicyMagic);
  put(p.hold_ticks);
  put(p.recover_ticks);
  put(p.freeze_ticks);
  for (const ChannelLimit& l : p.limits) {
    put(l.max_abs);
    put(l.max_step);
  }
}

bool decode_policy(const Word (&w)[kPolicyWords], SafetyPolicy& p) {
  Get g{w, 0};
  if (g.next() != kPolicyMagic) return false;
  p.hold_ticks = g.i64();
  p.recover_ticks = g.i64();
  p.freeze_ticks = g.i64();
  for (ChannelLimit& l : p.limits) {
    l.max_abs = g.f64();
    l.max_step = g.f64();
  }
  return p.hold_ticks >= 0 && p.recover_ticks >= 1 && p.freeze_ticks > p.hold_ticks;
}

void encode_maneuver(const Maneuver& m, Word (&w)[kManeuverWords]) {
  Put put{w, 0};
  put(kManeuverMagic);
  put(static_cast<std::int64_t>(m.count));
  for (const Segment& g : m.segments) {
    put(static_cast<Word>(g.kind));
    put(g.start_s);
    put(g.duration_s);
    put.vec<3>(g.from);
    put.vec<3>(g.to);
    put(g.omega_rad_s);
    put(g.blend_s);
  }
}

bool decode_maneuver(const Word (&w)[kManeuverWords], Maneuver& m) {
  Get g{w, 0};
  if (g.next() != kManeuverMagic) return false;
  const std::int64_t count = g.i64();
  if (count < 0 || count > kMaxSegments) return false;
  m.count = static_cast<int>(count);
  bool ok = true;
  for (Segment& s : m.segments) {
    ok = enumerator(g.next(), SegmentKind::kSinusoid, s.kind) && ok;
    s.start_s = g.f64();
    s.duration_s = g.f64();
    g.vec<3>(s.from);
    g.vec<3>(s.to);
    s.omega_rad_s = g.f64();
    s.blend_s = g.f64();
  }
  for (int i = 0; i < m.count; ++i) {
    const Segment& s = m.segments[i];
    const double v[] = {s.start_s, s.duration_s, s.omega_rad_s, s.blend_s, s.from(0), s.from(1), s.from(2),
                        s.to(0), s.to(1), s.to(2)};
    for (double x : v) ok = ok && x == x && x - x == 0.0;  // finite (no <cmath> on every target)
    ok = ok && s.duration_s > 0.0 && (s.kind != SegmentKind::kLine || (s.blend_s > 0.0 && 2.0 * s.blend_s <= s.duration_s));
  }
  return ok;
}

void encode_input(Op op, const CycleInput& in, Word (&w)[kInputWords]) {
  Put put{w, 0};
  put(static_cast<Word>(op));
  put(in.tick);
  put(static_cast<Word>(in.data));
  put(in.age.complete);
  put(in.age.oldest_tick);
  put(in.age.peer_lost);
  put(in.peer_restarted);
  put(in.sample.tick);
  put(in.sample.t_s);
  for_each_sample_field(in.sample, [&put](SampleField, const double* values, int length) {
    for (int j = 0; j < length; ++j) put(values[j]);
  });
}

void encode_set_policy(std::int64_t hold_ticks, std::int64_t recover_ticks, Word (&w)[kInputWords]) {
  CycleInput in;
  in.tick = hold_ticks;
  in.age.oldest_tick = recover_ticks;
  encode_input(Op::kSetPolicy, in, w);
}

bool decode_input(const Word (&w)[kInputWords], Op& op, CycleInput& in) {
  Get g{w, 0};
  if (!enumerator(g.next(), Op::kSetPolicy, op) || op == static_cast<Op>(0)) return false;
  in.tick = g.i64();
  if (!enumerator(g.next(), CycleInput::Data::kNoData, in.data)) return false;
  in.age.complete = g.next() != 0;
  in.age.oldest_tick = g.i64();
  in.age.peer_lost = g.next() != 0;
  in.peer_restarted = g.next() != 0;
  in.sample.tick = g.i64();
  in.sample.t_s = g.f64();
  for_each_sample_field(in.sample, [&g](SampleField, double* values, int length) {
    for (int j = 0; j < length; ++j) values[j] = g.f64();
  });
  return true;
}

void encode_output(const FlightCycle& cycle, Word (&w)[kOutputWords]) {
  const CycleOutput& out = cycle.output();
  Put put{w, 0};
  put_command(put, out.command);
  put(out.command_out);
  put(static_cast<Word>(out.mode));
  put(static_cast<Word>(cycle.mode()));
  put(out.event_count);
  for (const ModeEvent& e : out.events) {
    put(e.change.tick);
    put(static_cast<Word>(e.change.from));
    put(static_cast<Word>(e.change.to));
    put(static_cast<Word>(e.change.cause));
    put(static_cast<Word>(e.verdict.what));
    put(e.verdict.channel);
  }
  put(static_cast<Word>(out.verdict.what));
  put(out.verdict.channel);
  put(out.controller_ran);
  put_command(put, cycle.controller_command());
  const ControllerTelemetry& tm = cycle.telemetry();
  put(tm.tick);
  for (const Vec3* v : telemetry_vectors(tm)) put.vec(*v);
  put.vec(tm.fm_unsat);
  put(tm.grip_integral_Ns);
  put(static_cast<std::int64_t>(tm.saturated));
  put_stats(put, cycle.mode_stats());
  put_stats(put, cycle.monitor_stats());
}

bool decode_output(const Word (&w)[kOutputWords], CycleRecord& r) {
  Get g{w, 0};
  CycleOutput& out = r.output;
  if (!get_command(g, out.command)) return false;
  out.command_out = g.next() != 0;
  if (!enumerator(g.next(), Mode::kRecovering, out.mode) || !enumerator(g.next(), Mode::kRecovering, r.mode))
    return false;
  const std::int64_t events = g.i64();
  if (events < 0 || events > 2) return false;
  out.event_count = static_cast<int>(events);
  for (ModeEvent& e : out.events) {
    e.change.tick = g.i64();
    if (!enumerator(g.next(), Mode::kRecovering, e.change.from) || !enumerator(g.next(), Mode::kRecovering, e.change.to) ||
        !enumerator(g.next(), ModeCause::kRestarted, e.change.cause) ||
        !enumerator(g.next(), Plausibility::kFrozen, e.verdict.what))
      return false;
    e.verdict.channel = static_cast<int>(g.i64());
  }
  if (!enumerator(g.next(), Plausibility::kFrozen, out.verdict.what)) return false;
  out.verdict.channel = static_cast<int>(g.i64());
  out.controller_ran = g.next() != 0;
  if (!get_command(g, r.controller_command)) return false;
  ControllerTelemetry& tm = r.telemetry;
  tm.tick = g.i64();
  for (Vec3* v : telemetry_vectors(tm)) g.vec(*v);
  g.vec(tm.fm_unsat);
  tm.grip_integral_Ns = g.f64();
  tm.saturated = static_cast<std::int32_t>(g.i64());
  get_stats(g, r.mode_stats);
  get_stats(g, r.monitor_stats);
  return true;
}

}  // namespace flexarm::cycle_records
