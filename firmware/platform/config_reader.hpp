#pragma once
// Validated reading of the TOML configuration (init time only; may allocate and throw
// internally, never used in the control loop). Every read names its full key path, checks
// type and range, and every key a reader did not consume is reported as unknown.

#include <map>
#include <string>
#include <vector>

namespace toml {
inline namespace v3 {
class table;
}
}  // namespace toml

namespace flexarm {

// Optional record of every key the readers read: the value they used and whether the document
// set it (the test that config/paper.toml states every built-in default uses it).
struct ConfigTrace {
  struct Entry {
    std::string value;
    bool set = false;
  };
  std::map<std::string, Entry> keys;
};

// Accumulates human-readable errors such as "controller.ntsmc.p: must be odd".
struct ConfigErrors {
  std::vector<std::string> messages;
  ConfigTrace* trace = nullptr;
  // Each message once (two readers of one table, e.g. [faults], see the same mistake).
  void add(const std::string& path, const std::string& what) {
    const std::string m = path + ": " + what;
    for (const std::string& e : messages)
      if (e == m) return;
    messages.push_back(m);
  }
  bool ok() const { return messages.empty(); }
  std::string joined() const;
};

class TableReader {
 public:
  // `table` may be null (section absent): every read then returns its default.
  TableReader(const toml::table* table, std::string path, ConfigErrors& errors);
  ~TableReader();
  TableReader(const TableReader&) = delete;
  TableReader& operator=(const TableReader&) = delete;

  double number(const char* key, double def, double min, double max);
  long integer(const char* key, long def, long min, long max);
  bool boolean(const char* key, bool def);
  std::string choice(const char* key, const std::string& def, const std::vector<std::string>& allowed);
  std::string text(const char* key, const std::string& def);
  // Fixed-length array of numbers; out holds the defaults on entry.
  void numbers(const char* key, double* out, int n, double min, double max);

  const toml::table* subtable(const char* key);  // marks key as known; null when absent
  void elsewhere(const char* key);               // marks key as known: read by another reader
  const std::string& path() const { return path_; }

  // Reports keys present in the table but never read. Call after all reads.
  void finish();

 private:
  const void* node(const char* key);
  void record(const char* key, const std::string& value, bool set);
  double read_number(const char* key, double def, double min, double max);
  long read_integer(const char* key, long def, long min, long max);
  void read_numbers(const char* key, double* out, int n, double min, double max);
  std::string key_path(const char* key) const;
  const toml::table* table_;
  std::string path_;
  ConfigErrors& errors_;
  std::vector<std::string> known_;
  bool finished_ = false;
};

// "; did you mean 'x'?" for the candidate within a typo's distance of word, else "".
std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates);

// Parses a TOML file or string. On failure returns false and fills errors.
struct ParsedConfig;
class ConfigDocument {
 public:
  ConfigDocument();
  ~ConfigDocument();
  ConfigDocument(const ConfigDocument&) = delete;
  ConfigDocument& operator=(const ConfigDocument&) = delete;

  bool load_file(const std::string& path, ConfigErrors& errors);
  // where: the file's name, for errors as file:line:column ("": "TOML: line L, column C").
  bool load_string(const std::string& text, ConfigErrors& errors, const std::string& where = "");
  const toml::table& root() const;
  // The exact text that was loaded (for run-info messages and replay).
  const std::string& text() const { return text_; }

 private:
  struct Impl;
  Impl* impl_;
  std::string text_;
};

// Reads a whole text file ("" = no file: text stays empty). False with err set otherwise.
bool read_text_file(const std::string& path, std::string& text, std::string& err);

// Reads and parses the configuration a process runs with ("" = none: the built-in defaults).
// False with err set ("<file>: ..." or "invalid configuration:" and the errors) otherwise.
bool load_config_document(const std::string& path, ConfigDocument& doc, std::string& err);

// Checks that the document has only the known top-level sections.
void check_sections(const toml::table& root, ConfigErrors& errors);

}  // namespace flexarm
