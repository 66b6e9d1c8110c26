#include "platform/config_reader.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <toml++/toml.h>

namespace flexarm {

std::string ConfigErrors::joined() const {
  std::string out;
  for (const auto& m : messages) out += "  " + m + "\n";
  return out;
}

TableReader::TableReader(const toml::table* table, std::string path, ConfigErrors& errors)
    : table_(table), path_(std::move(path)), errors_(errors) {}

TableReader::~TableReader() = default;

std::string TableReader::key_path(const char* key) const { return path_.empty() ? key : path_ + "." + key; }

namespace {

std::string repr(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

}  // namespace

void TableReader::record(const char* key, const std::string& value, bool set) {
  if (errors_.trace != nullptr) errors_.trace->keys[key_path(key)] = ConfigTrace::Entry{value, set};
}

const void* TableReader::node(const char* key) {
  known_.emplace_back(key);
  if (!table_) return nullptr;
  return table_->get(key);
}

double TableReader::number(const char* key, double def, double min, double max) {
  const double v = read_number(key, def, min, max);
  record(key, repr(v), table_ != nullptr && table_->get(key) != nullptr);
  return v;
}

double TableReader::read_number(const char* key, double def, double min, double max) {
  const auto* n = static_cast<const toml::node*>(node(key));
  if (!n) return def;
  double v;
  if (auto f = n->value_exact<double>()) {
    v = *f;
  } else if (auto i = n->value_exact<int64_t>()) {
    v = static_cast<double>(*i);
  } else {
    errors_.add(key_path(key), "expected a number");
    return def;
  }
  if (!std::isfinite(v) || v < min || v > max) {
    std::ostringstream os;
    os << "value " << v << " out of range [" << min << ", " << max << "]";
    errors_.add(key_path(key), os.str());
    return def;
  }
  return v;
}

long TableReader::integer(const char* key, long def, long min, long max) {
  const long v = read_integer(key, def, min, max);
  record(key, std::to_string(v), table_ != nullptr && table_->get(key) != nullptr);
  return v;
}

long TableReader::read_integer(const char* key, long def, long min, long max) {
  const auto* n = static_cast<const toml::node*>(node(key));
  if (!n) return def;
  auto i = n->value_exact<int64_t>();
  if (!i) {
    errors_.add(key_path(key), "expected an integer");
    return def;
  }
  if (*i < min || *i > max) {
    std::ostringstream os;
    os << "value " << *i << " out of range [" << min << ", " << max << "]";
    errors_.add(key_path(key), os.str());
    return def;
  }
  return static_cast<long>(*i);
}

bool TableReader::boolean(const char* key, bool def) {
  const auto* n = static_cast<const toml::node*>(node(key));
  bool v = def;
  if (n) {
    if (auto b = n->value_exact<bool>())
      v = *b;
    else
      errors_.add(key_path(key), "expected true or false");
  }
  record(key, v ? "true" : "false", n != nullptr);
  return v;
}

std::string TableReader::text(const char* key, const std::string& def) {
  const auto* n = static_cast<const toml::node*>(node(key));
  std::string v = def;
  if (n) {
    if (auto s = n->value_exact<std::string>())
      v = *s;
    else
      errors_.add(key_path(key), "expected a string");
  }
  record(key, "\"" + v + "\"", n != nullptr);
  return v;
}

std::string TableReader::choice(const char* key, const std::string& def, const std::vector<std::string>& allowed) {
  const std::string v = text(key, def);
  if (std::find(allowed.begin(), allowed.end(), v) == allowed.end()) {
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
    errors_.add(key_path(key), "'" + v + "' is not one of: " + list);
    record(key, "\"" + def + "\"", table_ != nullptr && table_->get(key) != nullptr);
    return def;
  }
  return v;
}

void TableReader::numbers(const char* key, double* out, int n, double min, double max) {
  read_numbers(key, out, n, min, max);
  std::string v;
  for (int i = 0; i < n; ++i) v += (i ? ", " : "[") + repr(out[i]);
  record(key, v + "]", table_ != nullptr && table_->get(key) != nullptr);
}

void TableReader::read_numbers(const char* key, double* out, int n, double min, double max) {
  const auto* nd = static_cast<const toml::node*>(node(key));
  if (!nd) return;
  const toml::array* arr = nd->as_array();
  if (!arr || static_cast<int>(arr->size()) != n) {
    errors_.add(key_path(key), "expected an array of " + std::to_string(n) + " numbers");
    return;
  }
  for (int i = 0; i < n; ++i) {
    const toml::node& e = *arr->get(static_cast<size_t>(i));
    double v;
    if (auto f = e.value_exact<double>()) {
      v = *f;
    } else if (auto k = e.value_exact<int64_t>()) {
      v = static_cast<double>(*k);
    } else {
      errors_.add(key_path(key) + "[" + std::to_string(i) + "]", "expected a number");
      continue;
    }
    if (!std::isfinite(v) || v < min || v > max) {
      std::ostringstream os;
      os << "value " << v << " out of range [" << min << ", " << max << "]";
      errors_.add(key_path(key) + "[" + std::to_string(i) + "]", os.str());
      continue;
    }
    out[i] = v;
  }
}

const toml::table* TableReader::subtable(const char* key) {
  const auto* n = static_cast<const toml::node*>(node(key));
  if (!n) return nullptr;
  const toml::table* t = n->as_table();
  if (!t) errors_.add(key_path(key), "expected a table [" + key_path(key) + "]");
  return t;
}

void TableReader::elsewhere(const char* key) { known_.emplace_back(key); }

static std::size_t edit_distance(const std::string& a, const std::string& b) {  // Levenshtein
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates) {
  const std::string* best = nullptr;
  std::size_t best_d = std::max<std::size_t>(2, word.size() / 3) + 1;  // a typo, not another word
  for (const std::string& c : candidates) {
    const std::size_t d = edit_distance(word, c);
    if (d < best_d) {
      best_d = d;
      best = &c;
    }
  }
  return best ? "; did you mean '" + *best + "'?" : "";
}

void TableReader::finish() {
  finished_ = true;
  if (!table_) return;
  for (const auto& kv : *table_) {
    const std::string k(kv.first.str());
    if (std::find(known_.begin(), known_.end(), k) == known_.end())
      errors_.add(key_path(k.c_str()), "unknown key" + did_you_mean(k, known_));
  }
}

struct ConfigDocument::Impl {
  toml::table table;
};

ConfigDocument::ConfigDocument() : impl_(new Impl) {}
ConfigDocument::~ConfigDocument() { delete impl_; }

bool ConfigDocument::load_string(const std::string& text, ConfigErrors& errors, const std::string& where) {
  text_ = text;
  try {
    impl_->table = toml::parse(text_);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    if (where.empty()) {
      os << "line " << e.source().begin.line << ", column " << e.source().begin.column << ": " << e.description();
      errors.add("TOML", os.str());
    } else {  // file:line:column, as compilers say it (editors jump there)
      os << where << ':' << e.source().begin.line << ':' << e.source().begin.column;
      errors.add(os.str(), std::string("invalid TOML: ") + std::string(e.description()));
    }
    return false;
  }
  return true;
}

bool read_text_file(const std::string& path, std::string& text, std::string& err) {
  text.clear();
  if (path.empty()) return true;
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {  // opens fine and reads as empty: the defaults, silently
    err = path + ": is a directory, not a configuration file";
    return false;
  }
  std::ifstream f(path);
  if (!f) {
    err = path + ": cannot open configuration file";
    return false;
  }
  std::stringstream ss;
  ss << f.rdbuf();  // an empty file leaves ss failed with nothing read: the defaults, correctly
  text = ss.str();
  if (f.bad()) {
    err = path + ": cannot read configuration file";
    return false;
  }
  return true;
}

bool ConfigDocument::load_file(const std::string& path, ConfigErrors& errors) {
  std::string text, err;
  if (!read_text_file(path, text, err)) {
    errors.messages.push_back(err);  // "<path>: why"
    return false;
  }
  return load_string(text, errors, path);
}

const toml::table& ConfigDocument::root() const { return impl_->table; }

void check_sections(const toml::table& root, ConfigErrors& errors) {
  // [requirements] is the front door's (tools/flexarm_py/analysis/requirements.py): checked there.
  static const std::vector<std::string> kSections = {"scenario", "plant",  "controller",  "transport",
                                                     "safety",   "faults", "requirements"};
  for (const auto& kv : root) {
    const std::string k(kv.first.str());
    if (std::find(kSections.begin(), kSections.end(), k) == kSections.end())
      errors.add(k, "unknown section (expected scenario, plant, controller, transport, safety, faults, "
                    "requirements)" + did_you_mean(k, kSections));
    else if (!kv.second.is_table())
      errors.add(k, "expected a table [" + k + "]");
  }
}

bool load_config_document(const std::string& path, ConfigDocument& doc, std::string& err) {
  std::string text;
  if (!read_text_file(path, text, err)) return false;
  ConfigErrors errors;
  if (doc.load_string(text, errors, path)) return true;
  err = "invalid configuration:\n" + errors.joined();
  return false;
}

}  // namespace flexarm
