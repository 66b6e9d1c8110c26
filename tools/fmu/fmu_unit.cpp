#include "fmu_unit.hpp"

#include <cstdio>

#include "core/sample_channels.hpp"
#include "platform/config_reader.hpp"

namespace flexarm::fmu {

std::uint64_t fnv1a(const std::string& text, std::uint64_t h) {
  for (unsigned char c : text) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

std::string instantiation_token(const char* model_identifier, const std::string& config_text,
                                const std::string& gain_text) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "{flexarm:%s:config-%016llx:gain-%016llx}", model_identifier,
                static_cast<unsigned long long>(fnv1a(config_text)), static_cast<unsigned long long>(fnv1a(gain_text)));
  return buf;
}

bool read_resource(const std::string& resources_dir, const char* name, bool optional, std::string& text,
                   std::string& err) {
  std::string path = resources_dir;
  if (!path.empty() && path.back() != '/') path += '/';
  path += name;
  text.clear();
  if (std::FILE* f = std::fopen(path.c_str(), "rb")) {
    std::fclose(f);
  } else {
    if (optional) return true;
    err = path + ": missing (the FMU's resources carry its configuration)";
    return false;
  }
  return read_text_file(path, text, err);
}

void add_command_variables(std::vector<Variable>& v, Causality causality) {
  const char* what = causality == Causality::kInput ? "applied over [t_k, t_k+1) from doStep(t_k, h)"
                                                    : "command k, computed from the sample of t_k by doStep(t_k, h)";
  const char* names[kVrCommandCount] = {"tau_Nm[0]", "tau_Nm[1]", "tau_Nm[2]", "fm_N[0]", "fm_N[1]", "uj_N"};
  const char* units[kVrCommandCount] = {"N.m", "N.m", "N.m", "N", "N", "N"};
  const char* whats[kVrCommandCount] = {"joint torque on th1", "joint torque on th2", "joint torque on th3",
                                        "modal actuator force on eta1", "modal actuator force on eta2",
                                        "gripper squeeze command"};
  for (std::uint32_t i = 0; i < kVrCommandCount; ++i)
    v.push_back(Variable{names[i], kVrCommand + i, VarType::kFloat64, causality,
                         causality == Causality::kInput ? Variability::kContinuous : Variability::kDiscrete, units[i],
                         std::string(whats[i]) + ", " + what});
}

namespace {
const char* group_unit(SensorGroup g) {
  switch (g) {
    case SensorGroup::kBasePosition: case SensorGroup::kModalCoord: case SensorGroup::kHookPos: return "m";
    case SensorGroup::kBaseAttitude: case SensorGroup::kJointAngle: return "rad";
    case SensorGroup::kBaseSpeed: case SensorGroup::kModalRate: case SensorGroup::kHookRate: return "m/s";
    case SensorGroup::kBaseRate: case SensorGroup::kJointRate: return "rad/s";
    case SensorGroup::kGripForce: return "N";
    case SensorGroup::kCount: break;
  }
  return "";
}
}  // namespace

void add_sample_variables(std::vector<Variable>& v, Causality causality) {
  const char* what = causality == Causality::kOutput ? "sample of the state at the current time t_k"
                                                     : "the sample of t_k, read by doStep(t_k, h)";
  for (int c = 0; c < kSampleChannels; ++c)
    v.push_back(Variable{kSampleChannelTable[c].name, kVrSample + static_cast<std::uint32_t>(c), VarType::kFloat64,
                         causality, Variability::kContinuous, group_unit(kSampleChannelTable[c].group),
                         std::string("sensor channel ") + std::to_string(c) + ", " + what});
}

}  // namespace flexarm::fmu
