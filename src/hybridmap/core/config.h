#pragma once
/// Configuration: plain structs with defaults that declare their fields once, in a Visit method:
///
///   struct TsdfOptions {
///     double voxel_size_m = 0.02;
///     template <typename V> void Visit(V& v) { v("voxel_size_m", voxel_size_m, "voxel edge"); }
///     Status Validate() const;
///   };
///
/// Fields are bool, int, double, float, std::string, or nested structs with their own Visit.
/// A field may declare its choices or its range beside it:
///
///     v("depth", depth, "depth source", config::OneOf{"sensor, mvs, auto"});
///     v("threads", threads, "thread budget", config::Range{1, 256});
///
/// From that one declaration come YAML reading (unknown keys are errors), YAML writing (the
/// effective config beside every output), `key.sub=value` overrides, the check of the declared
/// choices and ranges (CheckDeclared, with messages naming the full key), a listing for --help
/// and the Markdown reference (docs/config.md).

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "hybridmap/core/status.h"

namespace hybridmap::config {

/// A key an options struct had before and its name now: a struct that lists them in a static
/// `RenamedKeys()` gets, for a config or override that still uses one, an error naming the new
/// key (instead of "unknown key").
/// The names a string field may take, ", "-separated (declared once, beside the field).
struct OneOf {
  std::string_view names;
  bool Contains(std::string_view value) const {
    size_t start = 0;
    while (start <= names.size()) {
      size_t end = names.find(',', start);
      if (end == std::string_view::npos) end = names.size();
      std::string_view name = names.substr(start, end - start);
      while (!name.empty() && name.front() == ' ') name.remove_prefix(1);
      if (name == value) return true;
      start = end + 1;
    }
    return false;
  }
};

/// The inclusive range of a number field (declared once, beside the field).
template <typename T>
struct Range {
  T min;
  T max;
};
template <typename T>
Range(T, T) -> Range<T>;

struct RenamedKey {
  const char* old_key;
  const char* new_key;
};

namespace internal {

template <typename T>
concept HasRenamedKeys = requires {
  T::RenamedKeys();
};

/// The error for `key` (a full dotted key) when it, or a section above it, was renamed.
template <typename T>
Status CheckRenamed(const std::string& key) {
  if constexpr (HasRenamedKeys<T>) {
    for (const RenamedKey& r : T::RenamedKeys()) {
      const std::string old_key = r.old_key;
      if (key == old_key || key.starts_with(old_key + ".")) {
        return InvalidArgumentError("config key '" + key + "' is now '" + r.new_key +
                                    key.substr(old_key.size()) + "'");
      }
    }
  }
  return Status::Ok();
}

template <typename T>
constexpr bool kIsSection = !std::is_arithmetic_v<T> && !std::is_same_v<T, std::string>;

template <typename T>
std::string TypeName() {
  if constexpr (std::is_same_v<T, bool>) return "a boolean (true/false)";
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) return "an integer";
  if constexpr (std::is_floating_point_v<T>) return "a number";
  return "a string";
}

class YamlWriter {
 public:
  explicit YamlWriter(const YAML::Node& node) : node_(node) {}
  template <typename F, typename... C>
  void operator()(const char* name, F& field, const char* /*doc*/, const C&... /*declared*/) {
    if constexpr (kIsSection<F>) {
      YamlWriter sub{YAML::Node(YAML::NodeType::Map)};
      field.Visit(sub);
      node_[name] = sub.node_;
    } else {
      node_[name] = field;
    }
  }
  YAML::Node node_;
};

class YamlReader {
 public:
  YamlReader(const YAML::Node& node, std::string prefix)
      : node_(node), prefix_(std::move(prefix)) {}

  template <typename F, typename... C>
  void operator()(const char* name, F& field, const char* /*doc*/, const C&... /*declared*/) {
    known_.insert(name);
    if (!status_.ok()) return;
    const YAML::Node child = node_[name];
    if (!child) return;
    const std::string key = prefix_ + name;
    if constexpr (kIsSection<F>) {
      if (!child.IsMap()) {
        status_ = InvalidArgumentError("config key '" + key + "' must be a section (a map)");
        return;
      }
      YamlReader sub(child, key + ".");
      field.Visit(sub);
      status_ = sub.Finish();
    } else {
      if (!child.IsScalar()) {
        status_ = InvalidArgumentError("config key '" + key + "' must be " + TypeName<F>());
        return;
      }
      try {
        field = child.as<F>();
      } catch (const YAML::Exception&) {
        status_ = InvalidArgumentError("config key '" + key + "' has value '" + child.Scalar() +
                                       "', which is not " + TypeName<F>());
      }
    }
  }

  /// The first error seen, or an error naming the first unknown key.
  Status Finish() const {
    if (!status_.ok()) return status_;
    for (const auto& kv : node_) {
      const std::string k = kv.first.as<std::string>();
      if (!known_.contains(k)) {
        std::string list;
        for (const std::string& s : known_) {
          if (!list.empty()) list += ", ";
          list += s;
        }
        return InvalidArgumentError("unknown config key '" + prefix_ + k +
                                    "' (known here: " + list + ")");
      }
    }
    return Status::Ok();
  }

 private:
  const YAML::Node& node_;
  std::string prefix_;
  std::set<std::string> known_;
  Status status_;
};

// A field's value as YAML writes it (0.05, not 0.050000000000000003).
template <typename F>
std::string ValueText(const F& field) {
  YAML::Emitter e;
  e.SetDoublePrecision(15);
  e.SetFloatPrecision(7);
  e << field;
  return e.c_str();
}

inline std::string DeclaredText() { return ""; }
inline std::string DeclaredText(const OneOf& o) { return "one of: " + std::string(o.names); }
template <typename T>
std::string DeclaredText(const Range<T>& r) {
  return "in [" + ValueText(r.min) + ", " + ValueText(r.max) + "]";
}

class Describer {
 public:
  explicit Describer(std::string prefix) : prefix_(std::move(prefix)) {}
  template <typename F, typename... C>
  void operator()(const char* name, F& field, const char* doc, const C&... declared) {
    if constexpr (kIsSection<F>) {
      Describer sub(prefix_ + name + ".");
      field.Visit(sub);
      out_ << sub.out_.str();
    } else {
      out_ << "  " << prefix_ << name << " = " << ValueText(field) << "\n      " << doc;
      ((out_ << " (" << DeclaredText(declared) << ")"), ...);
      out_ << "\n";
    }
  }
  std::ostringstream out_;

 private:
  std::string prefix_;
};

// Markdown table rows: | `key` | default | meaning |, sections flattened with dotted keys.
class MarkdownDescriber {
 public:
  MarkdownDescriber(std::string prefix, const std::set<std::string>* skip)
      : prefix_(std::move(prefix)), skip_(skip) {}
  template <typename F, typename... C>
  void operator()(const char* name, F& field, const char* doc, const C&... declared) {
    if (skip_ != nullptr && skip_->contains(name)) return;
    if constexpr (kIsSection<F>) {
      MarkdownDescriber sub(prefix_ + name + ".", nullptr);
      field.Visit(sub);
      out_ << sub.out_.str();
    } else {
      std::string value = ValueText(field);
      if (value.empty() || value == "\"\"") value = "(empty)";
      out_ << "| `" << prefix_ << name << "` | `" << value << "` | " << Escape(doc);
      ((out_ << " (" << Escape(DeclaredText(declared)) << ")"), ...);
      out_ << " |\n";
    }
  }
  std::ostringstream out_;

 private:
  static std::string Escape(std::string text) {
    std::string out;
    for (char c : text) {
      if (c == '|') out += "\\";
      out += c;
    }
    return out;
  }
  std::string prefix_;
  const std::set<std::string>* skip_;
};

// The top-level names a struct declares.
class NameCollector {
 public:
  template <typename F, typename... C>
  void operator()(const char* name, F& /*field*/, const char* /*doc*/, const C&... /*declared*/) {
    names_.insert(name);
  }
  std::set<std::string> names_;
};

// The first field whose value breaks its declared choices or range.
class Checker {
 public:
  explicit Checker(std::string prefix) : prefix_(std::move(prefix)) {}
  template <typename F, typename... C>
  void operator()(const char* name, F& field, const char* /*doc*/, const C&... declared) {
    if (!status_.ok()) return;
    if constexpr (kIsSection<F>) {
      Checker sub(prefix_ + name + ".");
      field.Visit(sub);
      status_ = sub.status_;
    } else {
      (Check(prefix_ + name, field, declared), ...);
    }
  }
  Status status_;

 private:
  template <typename F>
  void Check(const std::string& key, const F& field, const OneOf& o) {
    static_assert(std::is_same_v<F, std::string>, "OneOf is for string fields");
    if (!status_.ok() || o.Contains(field)) return;
    status_ =
        InvalidArgumentError(key + " = '" + field + "' is not one of " + std::string(o.names));
  }
  template <typename F, typename T>
  void Check(const std::string& key, const F& field, const Range<T>& r) {
    static_assert(std::is_arithmetic_v<F>, "Range is for number fields");
    if (!status_.ok()) return;
    if (!(field >= static_cast<F>(r.min) && field <= static_cast<F>(r.max))) {
      status_ = InvalidArgumentError(key + " = " + ValueText(field) + " must be in [" +
                                     ValueText(r.min) + ", " + ValueText(r.max) + "]");
    }
  }
  std::string prefix_;
};

}  // namespace internal

template <typename T>
YAML::Node ToYaml(const T& options) {
  internal::YamlWriter writer{YAML::Node(YAML::NodeType::Map)};
  const_cast<T&>(options).Visit(writer);  // Visit only reads through the writer.
  return writer.node_;
}

template <typename T>
std::string ToYamlString(const T& options) {
  YAML::Emitter e;
  e << ToYaml(options);
  return std::string(e.c_str()) + "\n";
}

/// Reads the keys present in `node` into `options` (absent keys keep their values). `where`
/// (a file name, say) prefixes every error message.
template <typename T>
Status FromYaml(const YAML::Node& node, T* options, std::string_view where) {
  if (!node || node.IsNull()) return Status::Ok();
  if (!node.IsMap()) return InvalidArgumentError(std::string(where) + ": config must be a map");
  for (const auto& kv : node) {
    HM_RETURN_IF_ERROR(internal::CheckRenamed<T>(kv.first.as<std::string>()).WithContext(where));
  }
  internal::YamlReader reader(node, "");
  options->Visit(reader);
  return reader.Finish().WithContext(where);
}

/// Loads a YAML file into `options` (keys absent from the file keep their values).
template <typename T>
Status LoadFile(const std::string& path, T* options) {
  YAML::Node node;
  try {
    node = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    return NotFoundError("cannot open config file '" + path + "'");
  } catch (const YAML::Exception& e) {
    return InvalidArgumentError("config file '" + path + "' is not valid YAML: " + e.what());
  }
  return FromYaml(node, options, path);
}

/// Applies "section.key=value" to `options`. Fails on an unknown key or a value of the wrong type.
template <typename T>
Status ApplyOverride(std::string_view assignment, T* options) {
  const size_t eq = assignment.find('=');
  if (eq == std::string_view::npos || eq == 0) {
    return InvalidArgumentError("override '" + std::string(assignment) +
                                "' is not of the form key=value");
  }
  const std::string key(assignment.substr(0, eq));
  const std::string value(assignment.substr(eq + 1));
  HM_RETURN_IF_ERROR(internal::CheckRenamed<T>(key));
  YAML::Node root = ToYaml(*options);
  YAML::Node node = root;
  std::string part;
  std::istringstream parts(key);
  std::vector<std::string> path;
  while (std::getline(parts, part, '.')) path.push_back(part);
  for (size_t i = 0; i < path.size(); ++i) {
    if (!node.IsMap() || !node[path[i]]) {
      return InvalidArgumentError("unknown config key '" + key + "' in override '" +
                                  std::string(assignment) + "'");
    }
    if (i + 1 < path.size()) {
      node.reset(node[path[i]]);
    } else {
      if (node[path[i]].IsMap()) {
        return InvalidArgumentError("config key '" + key + "' is a section, not a value");
      }
      node[path[i]] = value;
    }
  }
  return FromYaml(root, options, "override '" + std::string(assignment) + "'");
}

/// One line per key, "  key = default" and its documentation, for --help.
template <typename T>
std::string Describe(const T& options) {
  internal::Describer d("");
  const_cast<T&>(options).Visit(d);
  return d.out_.str();
}

/// The first field of `options` (and its sections) whose value breaks its declared choices or
/// range (OneOf, Range), with a message naming the full key; Ok when all hold.
template <typename T>
Status CheckDeclared(const T& options, const std::string& prefix = "") {
  internal::Checker c(prefix);
  const_cast<T&>(options).Visit(c);  // Visit only reads through the checker.
  return c.status_;
}

/// The names of the keys `options` declares at its top level.
template <typename T>
std::set<std::string> TopLevelNames(const T& options) {
  internal::NameCollector c;
  const_cast<T&>(options).Visit(c);
  return c.names_;
}

/// A Markdown table of every key (dotted), its default and its documentation with its declared
/// choices or range; the top-level keys in `skip` (and their sections) are left out.
template <typename T>
std::string DescribeMarkdown(const T& options, const std::set<std::string>& skip = {}) {
  internal::MarkdownDescriber d("", &skip);
  const_cast<T&>(options).Visit(d);
  return "| key | default | meaning |\n|---|---|---|\n" + d.out_.str();
}

/// Writes the effective config as YAML.
template <typename T>
Status WriteFile(const std::string& path, const T& options) {
  std::ofstream out(path);
  if (!out) return IoError("cannot write config file '" + path + "'");
  out << ToYamlString(options);
  return out ? Status::Ok() : IoError("failed writing config file '" + path + "'");
}

/// A command line's config: the YAML file `path` (none when empty), then each `key=value` of
/// `overrides` in order (ApplyOverride).
template <typename T>
Status LoadFileAndOverrides(const std::string& path, const std::vector<std::string>& overrides,
                            T* options) {
  if (!path.empty()) HM_RETURN_IF_ERROR(LoadFile(path, options));
  for (const std::string& o : overrides) HM_RETURN_IF_ERROR(ApplyOverride(o, options));
  return Status::Ok();
}

}  // namespace hybridmap::config
