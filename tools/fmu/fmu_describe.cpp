// flexarm_fmu_describe: the model description of a flexarm FMU (FMI 2.0 or 3.0), written from
// the unit's own variable table (fmu_unit.hpp: the sample's channels from
// core/sample_channels.hpp, never a second list) and the start values of the configuration in
// the FMU's resources, with the instantiation token the shared library checks. Behind
// `tools/flexarm fmu`; `--markdown` writes the variables table of docs/fmi.md instead.
//
//   flexarm_fmu_describe --unit plant|controller --fmi 2|3 --resources DIR --out FILE
//                        [--version TEXT] [--markdown]
//
// Exit 0, or 2 with the reason (bad arguments, a configuration the unit refuses, an unwritable file).

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>

#include "controller_unit.hpp"
#include "plant_unit.hpp"

namespace {

using namespace flexarm::fmu;

constexpr const char* kUsage =
    "usage: flexarm_fmu_describe --unit plant|controller --fmi 2|3 --resources DIR --out FILE\n"
    "                            [--version TEXT] [--markdown]\n"
    "  Writes FILE: the modelDescription.xml of the flexarm plant or controller FMU for FMI 2.0 or 3.0,\n"
    "  its start values and instantiation token from DIR (the FMU's resources: config.toml and, when\n"
    "  the AVSC design is not the compiled-in one, avsc_gain.json). --markdown: the variables table.\n";

int fail(const std::string& msg) {
  std::fprintf(stderr, "flexarm_fmu_describe: error: %s\n", msg.c_str());
  return 2;
}

std::string xml(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

std::string number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

const char* causality(Causality c) {
  switch (c) {
    case Causality::kIndependent: return "independent";
    case Causality::kParameter: return "parameter";
    case Causality::kInput: return "input";
    case Causality::kOutput: return "output";
  }
  return "";
}
const char* variability(Variability v) {
  switch (v) {
    case Variability::kContinuous: return "continuous";
    case Variability::kDiscrete: return "discrete";
    case Variability::kFixed: return "fixed";
  }
  return "";
}
const char* type3(VarType t) {
  switch (t) {
    case VarType::kFloat64: return "Float64";
    case VarType::kInt32: return "Int32";
    case VarType::kBoolean: return "Boolean";
    case VarType::kString: return "String";
  }
  return "";
}
const char* type2(VarType t) {
  switch (t) {
    case VarType::kFloat64: return "Real";
    case VarType::kInt32: return "Integer";
    case VarType::kBoolean: return "Boolean";
    case VarType::kString: return "String";
  }
  return "";
}

// The start value of a variable that has one (inputs and parameters), as its text.
bool start_of(const Unit& u, const Variable& v, std::string& out) {
  if (v.causality != Causality::kInput && v.causality != Causality::kParameter) return false;
  switch (v.type) {
    case VarType::kFloat64: {
      double x = 0;
      if (v.causality == Causality::kInput) x = 0.0;
      else u.get_float64(v.vr, x);
      out = number(x);
      return true;
    }
    case VarType::kInt32: {
      std::int32_t x = 0;
      u.get_int32(v.vr, x);
      out = std::to_string(x);
      return true;
    }
    case VarType::kBoolean: {
      bool x = false;
      u.get_boolean(v.vr, x);
      out = x ? "true" : "false";
      return true;
    }
    case VarType::kString: {
      const char* x = "";
      u.get_string(v.vr, x);
      out = x;
      return true;
    }
  }
  return false;
}

std::string describe(const Unit& u, int fmi, const std::string& version, double step) {
  const std::vector<Variable>& vars = u.variables();
  std::string units_xml;
  std::vector<std::string> units;
  for (const Variable& v : vars)
    if (!v.unit.empty() && std::find(units.begin(), units.end(), v.unit) == units.end()) units.push_back(v.unit);
  for (const std::string& n : units) units_xml += "    <Unit name=\"" + xml(n) + "\"/>\n";
  std::string cats;
  for (int c = 0; c < static_cast<int>(LogCategory::kCount); ++c)
    cats += std::string("    <Category name=\"") + kLogCategoryName[c] + "\" description=\"" + kLogCategoryText[c] +
            "\"/>\n";
  const bool plant = std::strcmp(u.model_identifier(), "flexarm_plant") == 0;
  const std::string what = plant ? "flexarm plant: free-floating base, 3-link arm (link 3 flexible, 2 assumed modes), "
                                   "grasped payload, sensors; RK4 per control period"
                                 : "flexarm flight controller: the flight software's cycle (sample monitor, modes, "
                                   "composite NTSMC + grasp + AVSC law, output check)";
  const std::string id = u.model_identifier();
  std::string o = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  o += "<fmiModelDescription\n  fmiVersion=\"" + std::string(fmi == 3 ? "3.0" : "2.0") + "\"\n  modelName=\"" + id +
       "\"\n  " + (fmi == 3 ? "instantiationToken" : "guid") + "=\"" + xml(u.token()) + "\"\n  description=\"" +
       xml(what) + "\"\n  generationTool=\"flexarm_fmu_describe\"\n  version=\"" + xml(version) +
       "\"\n  variableNamingConvention=\"structured\"" + (fmi == 2 ? "\n  numberOfEventIndicators=\"0\"" : "") + ">\n";
  if (fmi == 3)
    o += "  <CoSimulation modelIdentifier=\"" + id +
         "\" canHandleVariableCommunicationStepSize=\"true\" canGetAndSetFMUState=\"true\" "
         "canSerializeFMUState=\"false\" hasEventMode=\"false\" providesIntermediateUpdate=\"false\" "
         "canReturnEarlyAfterIntermediateUpdate=\"false\"/>\n";
  else
    o += "  <CoSimulation modelIdentifier=\"" + id +
         "\" canHandleVariableCommunicationStepSize=\"true\" canGetAndSetFMUstate=\"true\" "
         "canSerializeFMUstate=\"false\" canNotUseMemoryManagementFunctions=\"true\"/>\n";
  if (!units.empty()) o += "  <UnitDefinitions>\n" + units_xml + "  </UnitDefinitions>\n";
  o += "  <LogCategories>\n" + cats + "  </LogCategories>\n";
  o += "  <DefaultExperiment startTime=\"0\" stopTime=\"" + number(kDefaultStopTime) + "\" stepSize=\"" +
       number(step) + "\"/>\n";
  o += "  <ModelVariables>\n";
  std::vector<std::size_t> outputs;
  for (std::size_t i = 0; i < vars.size(); ++i) {
    const Variable& v = vars[i];
    std::string start;
    const bool has_start = start_of(u, v, start);
    const std::string common = "name=\"" + xml(v.name) + "\" valueReference=\"" + std::to_string(v.vr) +
                               "\" causality=\"" + causality(v.causality) + "\" variability=\"" +
                               variability(v.variability) + "\" description=\"" + xml(v.description) + "\"";
    if (v.causality == Causality::kOutput) outputs.push_back(i);
    if (fmi == 3) {
      o += std::string("    <") + type3(v.type) + " " + common;
      if (!v.unit.empty()) o += " unit=\"" + xml(v.unit) + "\"";
      if (v.causality == Causality::kParameter) o += " initial=\"exact\"";
      if (has_start && v.type == VarType::kString) {
        o += ">\n      <Start value=\"" + xml(start) + "\"/>\n    </String>\n";
      } else {
        if (has_start) o += " start=\"" + xml(start) + "\"";
        o += "/>\n";
      }
    } else {
      o += "    <ScalarVariable " + common;
      if (v.causality == Causality::kParameter) o += " initial=\"exact\"";
      o += ">\n      <" + std::string(type2(v.type));
      if (!v.unit.empty()) o += " unit=\"" + xml(v.unit) + "\"";
      if (has_start) o += " start=\"" + xml(start) + "\"";
      o += "/>\n    </ScalarVariable>\n";
    }
  }
  o += "  </ModelVariables>\n  <ModelStructure>\n";
  if (fmi == 3) {
    for (std::size_t i : outputs) o += "    <Output valueReference=\"" + std::to_string(vars[i].vr) + "\"/>\n";
    for (std::size_t i : outputs)
      o += "    <InitialUnknown valueReference=\"" + std::to_string(vars[i].vr) + "\"/>\n";
  } else {
    o += "    <Outputs>\n";
    for (std::size_t i : outputs) o += "      <Unknown index=\"" + std::to_string(i + 1) + "\"/>\n";
    o += "    </Outputs>\n    <InitialUnknowns>\n";
    for (std::size_t i : outputs) o += "      <Unknown index=\"" + std::to_string(i + 1) + "\"/>\n";
    o += "    </InitialUnknowns>\n";
  }
  o += "  </ModelStructure>\n</fmiModelDescription>\n";
  return o;
}

std::string markdown(const Unit& u) {
  std::string o = "| name | value reference | causality | variability | type | unit | start | description |\n"
                  "|---|---|---|---|---|---|---|---|\n";
  for (const Variable& v : u.variables()) {
    std::string start;
    if (!start_of(u, v, start)) start = "";
    o += "| `" + v.name + "` | " + std::to_string(v.vr) + " | " + causality(v.causality) + " | " +
         variability(v.variability) + " | " + type3(v.type) + " | " + v.unit + " | " + start + " | " +
         v.description + " |\n";
  }
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  std::string unit_name, fmi_text, resources, out, version = "0", *want = nullptr;
  bool md = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::printf("%s", kUsage);
      return 0;
    }
    if (a == "--markdown") {
      md = true;
      continue;
    }
    if (a == "--unit") want = &unit_name;
    else if (a == "--fmi") want = &fmi_text;
    else if (a == "--resources") want = &resources;
    else if (a == "--out") want = &out;
    else if (a == "--version") want = &version;
    else return fail("unknown argument " + a + "\n" + kUsage);
    if (i + 1 >= argc) return fail(a + " needs a value\n" + kUsage);
    *want = argv[++i];
  }
  if (unit_name != "plant" && unit_name != "controller") return fail("--unit plant|controller\n" + std::string(kUsage));
  if (fmi_text != "2" && fmi_text != "3") return fail("--fmi 2|3\n" + std::string(kUsage));
  if (resources.empty() || out.empty()) return fail("--resources and --out are required\n" + std::string(kUsage));
  std::unique_ptr<Unit> u;
  if (unit_name == "plant") u = std::make_unique<PlantUnit>();
  else u = std::make_unique<ControllerUnit>();
  std::string err;
  if (!u->configure(resources, err)) return fail(err);
  const std::string text = md ? markdown(*u) : describe(*u, fmi_text == "3" ? 3 : 2, version, u->control_period());
  std::FILE* f = std::fopen(out.c_str(), "wb");
  if (f == nullptr) return fail(out + ": cannot write: " + std::strerror(errno));
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (std::fclose(f) != 0 || !ok) return fail(out + ": write failed");
  return 0;
}
