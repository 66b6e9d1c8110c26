#pragma once
// The sensor sample's layout, the one table (core/interfaces.hpp SensorSample holds it; the
// checks below hold the struct to the table):
//  - FLEXARM_SAMPLE_FIELDS: the fields after tick and t_s, in order, with their lengths; the LCM
//    conversion (drivers/lcm/lcm_messages.hpp), the transports' finiteness check
//    (fsw/sample_validation.hpp), the monitor's pass and the PIL records (target/pil_format.hpp)
//    go through it, so a field there that the LCM type lacks does not compile;
//  - kSampleChannelTable: each channel (an element of a field) by index, base_pose[0] = 0 ..
//    hook_rate_mps = 18, with its name and its plausibility group and rate channel. One naming
//    for the sample monitor, the plant's sensor faults, the mode events and the configuration
//    ("joint_angle[1]").
// tests/py/test_sample_layout.py holds the LCM type (lcm_types/sensor_sample_t.lcm), the DBC and
// the Python readers to this table.

#include <cstddef>
#include <cstdint>

#include "core/interfaces.hpp"

// X(name, length): a SensorSample field, double[length] (length 1: a double).
#define FLEXARM_SAMPLE_FIELDS(X) \
  X(base_pose, 3)                \
  X(base_rate, 3)                \
  X(joint_angle, 3)              \
  X(joint_rate, 3)               \
  X(modal_coord, 2)              \
  X(modal_rate, 2)               \
  X(grip_force_N, 1)             \
  X(hook_pos_m, 1)               \
  X(hook_rate_mps, 1)

namespace flexarm {

// The plausibility groups of the channels (core/cycle/safety_policy.hpp's limits, [safety]'s keys).
enum class SensorGroup : std::uint8_t {
  kBasePosition, kBaseAttitude, kBaseSpeed, kBaseRate, kJointAngle, kJointRate, kModalCoord, kModalRate,
  kGripForce, kHookPos, kHookRate, kCount
};
constexpr int kSensorGroups = static_cast<int>(SensorGroup::kCount);

enum class SampleField : std::uint8_t {
#define FLEXARM_FIELD_ID(name, length) name,
  FLEXARM_SAMPLE_FIELDS(FLEXARM_FIELD_ID)
#undef FLEXARM_FIELD_ID
      kCount
};
constexpr int kSampleFields = static_cast<int>(SampleField::kCount);

constexpr int kSampleFieldLength[kSampleFields] = {
#define FLEXARM_FIELD_LENGTH(name, length) length,
    FLEXARM_SAMPLE_FIELDS(FLEXARM_FIELD_LENGTH)
#undef FLEXARM_FIELD_LENGTH
};
constexpr const char* kSampleFieldName[kSampleFields] = {
#define FLEXARM_FIELD_NAME(name, length) #name,
    FLEXARM_SAMPLE_FIELDS(FLEXARM_FIELD_NAME)
#undef FLEXARM_FIELD_NAME
};

// The index of a field's first channel.
constexpr int first_channel(SampleField f) {
  int c = 0;
  for (int i = 0; i < static_cast<int>(f); ++i) c += kSampleFieldLength[i];
  return c;
}
constexpr int kSampleChannels = first_channel(SampleField::kCount);

struct SampleChannel {
  const char* name;
  SensorGroup group;
  int rate;  // the channel measuring this one's rate of change, -1 if none (the frozen check)
};

constexpr SampleChannel kSampleChannelTable[kSampleChannels] = {
    {"base_pose[0]", SensorGroup::kBasePosition, 3},  {"base_pose[1]", SensorGroup::kBasePosition, 4},
    {"base_pose[2]", SensorGroup::kBaseAttitude, 5},  {"base_rate[0]", SensorGroup::kBaseSpeed, -1},
    {"base_rate[1]", SensorGroup::kBaseSpeed, -1},    {"base_rate[2]", SensorGroup::kBaseRate, -1},
    {"joint_angle[0]", SensorGroup::kJointAngle, 9},  {"joint_angle[1]", SensorGroup::kJointAngle, 10},
    {"joint_angle[2]", SensorGroup::kJointAngle, 11}, {"joint_rate[0]", SensorGroup::kJointRate, -1},
    {"joint_rate[1]", SensorGroup::kJointRate, -1},   {"joint_rate[2]", SensorGroup::kJointRate, -1},
    {"modal_coord[0]", SensorGroup::kModalCoord, 14}, {"modal_coord[1]", SensorGroup::kModalCoord, 15},
    {"modal_rate[0]", SensorGroup::kModalRate, -1},   {"modal_rate[1]", SensorGroup::kModalRate, -1},
    {"grip_force_N", SensorGroup::kGripForce, -1},    {"hook_pos_m", SensorGroup::kHookPos, 18},
    {"hook_rate_mps", SensorGroup::kHookRate, -1},
};

namespace sample_layout {

constexpr bool same_text(const char* a, const char* b, int n) {
  for (int i = 0; i < n; ++i)
    if (a[i] != b[i]) return false;
  return true;
}
constexpr int length_of(const char* s) {
  int n = 0;
  while (s[n] != '\0') ++n;
  return n;
}
// Channel c's name is its field's, with "[i]" for an element of a field longer than 1.
constexpr bool channel_named_by_its_field(int c) {
  int f = 0;
  while (first_channel(static_cast<SampleField>(f + 1)) <= c) ++f;
  const int i = c - first_channel(static_cast<SampleField>(f));
  const char* field = kSampleFieldName[f];
  const char* name = kSampleChannelTable[c].name;
  const int n = length_of(field);
  if (kSampleFieldLength[f] == 1) return length_of(name) == n && same_text(name, field, n);
  return length_of(name) == n + 3 && same_text(name, field, n) && name[n] == '[' && name[n + 1] == '0' + i &&
         name[n + 2] == ']';
}
constexpr bool channels_named_by_their_fields() {
  for (int c = 0; c < kSampleChannels; ++c)
    if (!channel_named_by_its_field(c)) return false;
  return true;
}
static_assert(channels_named_by_their_fields(), "kSampleChannelTable's names follow FLEXARM_SAMPLE_FIELDS");

// The struct holds the table: tick, t_s, then the fields in the table's order, doubles, no gaps.
#define FLEXARM_FIELD_OFFSET(name, length)                                                            \
  static_assert(offsetof(SensorSample, name) ==                                                       \
                    2 * sizeof(double) + sizeof(double) * first_channel(SampleField::name) &&         \
                    sizeof(SensorSample::name) == sizeof(double) * length,                            \
                "SensorSample's " #name " is where FLEXARM_SAMPLE_FIELDS puts it");
FLEXARM_SAMPLE_FIELDS(FLEXARM_FIELD_OFFSET)
#undef FLEXARM_FIELD_OFFSET
static_assert(sizeof(SensorSample) == (2 + kSampleChannels) * sizeof(double), "SensorSample has only the table's fields");

inline double* data(double& x) { return &x; }
inline const double* data(const double& x) { return &x; }
template <std::size_t N>
double* data(double (&a)[N]) { return a; }
template <std::size_t N>
const double* data(const double (&a)[N]) { return a; }

// to = from, a field of one struct into the same field of another (a length that differs does
// not compile).
inline void copy(double& to, const double& from) { to = from; }
template <std::size_t N>
void copy(double (&to)[N], const double (&from)[N]) {
  for (std::size_t i = 0; i < N; ++i) to[i] = from[i];
}

}  // namespace sample_layout

// f(field, values, length) for each field of s in the table's order.
template <class Sample, class F>
void for_each_sample_field(Sample& s, F&& f) {
#define FLEXARM_VISIT_FIELD(name, length) f(SampleField::name, sample_layout::data(s.name), length);
  FLEXARM_SAMPLE_FIELDS(FLEXARM_VISIT_FIELD)
#undef FLEXARM_VISIT_FIELD
}

// Copies every field of the table between two structs that have them (SensorSample, the LCM
// type): tick and t_s are the caller's.
template <class To, class From>
void copy_sample_fields(To& to, const From& from) {
#define FLEXARM_COPY_FIELD(name, length) sample_layout::copy(to.name, from.name);
  FLEXARM_SAMPLE_FIELDS(FLEXARM_COPY_FIELD)
#undef FLEXARM_COPY_FIELD
}

inline const char* sample_channel_name(int c) {
  return c >= 0 && c < kSampleChannels ? kSampleChannelTable[c].name : "none";
}

// Channel c of s (c clamped to [0, kSampleChannels)).
inline double& sample_channel(SensorSample& s, int c) {
  const int k = c < 0 ? 0 : (c >= kSampleChannels ? kSampleChannels - 1 : c);
  double* v = nullptr;
  for_each_sample_field(s, [&](SampleField f, double* values, int length) {
    const int i = k - first_channel(f);
    if (i >= 0 && i < length) v = values + i;
  });
  return *v;
}

inline double sample_channel(const SensorSample& s, int c) { return sample_channel(const_cast<SensorSample&>(s), c); }

}  // namespace flexarm
