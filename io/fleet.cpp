#include "io/fleet.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "bomhe/models/types.hpp"
#include "io/atomic_file.hpp"
#include "io/file_error.hpp"
#include "io/learn_job.hpp"
#include "io/run_files.hpp"
#include "io/validate_job.hpp"

namespace bomhe::io {

namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

// One CSV line: fields separated by commas, a field in double quotes may hold commas and "" for ".
std::vector<std::string> csv_fields(const std::string& line, const std::string& where) {
  std::vector<std::string> fields(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        fields.back() += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        fields.back() += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      fields.emplace_back();
    } else {
      fields.back() += c;
    }
  }
  if (quoted) throw InvalidInput(where + ": a quoted field is not closed");
  for (std::string& f : fields) {
    const auto b = f.find_first_not_of(" \t\r"), e = f.find_last_not_of(" \t\r");
    f = b == std::string::npos ? std::string() : f.substr(b, e - b + 1);
  }
  return fields;
}

std::string csv_quote(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
  return q + "\"";
}

bool valid_name(const std::string& n) {
  if (n.empty() || n.front() == '.' || n == "summary" || n == "fleet") return false;
  return std::all_of(n.begin(), n.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
           c == '_' || c == '-';
  });
}

std::uint64_t fnv1a(std::uint64_t h, const std::string& bytes) {
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

// The content hash of a row: its fields, the overrides that change results, bomhe's version and the
// bytes of every file it read (a missing file hashes as such, so the row runs again).
std::string row_hash(const FleetRow& row, const FleetOptions& o, const std::vector<std::string>& inputs) {
  std::uint64_t h = 14695981039346656037ull;
  std::ostringstream head;
  head << "bomhe-fleet 1\n"
       << o.version << "\n"
       << row.name << "\n"
       << row.record << "\n"
       << row.spec << "\n"
       << row.columns << "\n"
       << row.validation << "\n"
       << o.batch << " " << o.budget << " " << (o.seed ? std::to_string(*o.seed) : "-") << "\n";
  h = fnv1a(h, head.str());
  for (const std::string& path : inputs) {
    h = fnv1a(h, path + "\n");
    std::string bytes;
    try {
      bytes = read_text_file(path);
      h = fnv1a(h, std::to_string(bytes.size()) + "\n");
    } catch (const std::exception&) {
      h = fnv1a(h, "missing\n");
    }
    h = fnv1a(h, bytes);
  }
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(h));
  return text;
}

std::string result_path(const std::string& out, const std::string& name) {
  return out + "/" + name + ".json";
}
std::string validation_path(const std::string& out, const std::string& name) {
  return out + "/" + name + ".validation.json";
}
std::string status_path(const std::string& out, const std::string& name) {
  return out + "/" + name + ".status.json";
}

// The fleet's own bookkeeping (status files, fleet.json): read plainly, not as inputs of the run,
// since the run writes them again (io/run_files.hpp refuses an output that is an input).
std::optional<json> read_json_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream text;
  text << in.rdbuf();
  if (!in.good() && !in.eof()) return std::nullopt;
  try {
    return json::parse(text.str());
  } catch (const std::exception&) {
    return std::nullopt;  // unreadable or torn: as if absent, the row runs again
  }
}

bool exists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

// The row is complete: its status says ok, its files are there and its inputs hash as they did.
bool complete(const FleetRow& row, const std::string& out, const FleetOptions& o) {
  const std::optional<json> status = read_json_file(status_path(out, row.name));
  if (!status || !status->is_object() || status->value("status", "") != "ok") return false;
  if (!exists(result_path(out, row.name))) return false;
  if (status->value("validation_file", "") != "" && !exists(validation_path(out, row.name))) return false;
  std::vector<std::string> inputs;
  if (status->contains("inputs") && (*status)["inputs"].is_array())
    for (const json& p : (*status)["inputs"])
      if (p.is_string()) inputs.push_back(p.get<std::string>());
  return status->value("hash", "") == row_hash(row, o, inputs);
}

json vector_json(const Vec& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(std::isfinite(v[i]) ? json(v[i]) : json(nullptr));
  return a;
}

// The summary entry of a row from its status file (or "missing").
json summary_entry(const std::string& out, const std::string& name) {
  const std::optional<json> status = read_json_file(status_path(out, name));
  json e;
  e["name"] = name;
  if (!status || !status->is_object()) {
    e["status"] = "missing";
    e["message"] = "not run (or not finished)";
    return e;
  }
  for (const char* key : {"status", "message", "objective", "value", "seconds", "fit_percent", "one_step_rms",
                          "simulation_rms", "warnings", "result_file", "validation_file"})
    if (status->contains(key)) e[key] = (*status)[key];
  return e;
}

std::string join_numbers(const json& a) {
  std::string s;
  if (!a.is_array()) return s;
  for (const json& v : a) {
    if (!s.empty()) s += ";";
    if (v.is_number()) {
      char text[32];
      std::snprintf(text, sizeof text, "%.17g", v.get<double>());
      s += text;
    } else {
      s += "nan";
    }
  }
  return s;
}

FleetSummary write_summary(const std::string& out, const std::vector<std::string>& names, int skipped) {
  FleetSummary summary;
  summary.skipped = skipped;
  std::ostringstream csv;
  csv << "name,status,objective,value,seconds,fit_percent,one_step_rms,simulation_rms,warnings,message\n";
  for (const std::string& name : names) {
    const json e = summary_entry(out, name);
    const std::string status = e.value("status", "missing");
    (status == "ok" ? summary.ok : status == "missing" ? summary.missing : summary.failed)++;
    std::string warnings;
    if (e.contains("warnings") && e["warnings"].is_array())
      for (const json& w : e["warnings"]) warnings += (warnings.empty() ? "" : " | ") + w.get<std::string>();
    auto number = [&](const char* key) {
      if (!e.contains(key) || !e[key].is_number()) return std::string();
      char text[32];
      std::snprintf(text, sizeof text, "%.17g", e[key].get<double>());
      return std::string(text);
    };
    csv << csv_quote(name) << "," << status << "," << e.value("objective", "") << "," << number("value")
        << "," << number("seconds") << "," << join_numbers(e.value("fit_percent", json())) << ","
        << join_numbers(e.value("one_step_rms", json())) << ","
        << join_numbers(e.value("simulation_rms", json())) << "," << csv_quote(warnings) << ","
        << csv_quote(e.value("message", "")) << "\n";
    summary.rows.push_back(e);
  }
  json j;
  j["format"] = "bomhe-fleet-summary";
  j["rows"] = summary.rows;
  j["ok"] = summary.ok;
  j["failed"] = summary.failed;
  j["missing"] = summary.missing;
  write_output(out + "/summary.json", j.dump(2) + "\n");
  write_output(out + "/summary.csv", csv.str());
  return summary;
}

std::string duration(double s) {
  char text[32];
  if (!std::isfinite(s)) return "?";
  if (s < 90)
    std::snprintf(text, sizeof text, "%.0f s", s);
  else if (s < 5400)
    std::snprintf(text, sizeof text, "%.1f min", s / 60);
  else
    std::snprintf(text, sizeof text, "%.1f h", s / 3600);
  return text;
}

}  // namespace

FleetManifest read_fleet_manifest(const std::string& path) {
  FleetManifest m;
  m.path = path;
  const std::string text = read_text_file(path);
  const fs::path dir = fs::path(path).parent_path();
  auto resolve = [&](const std::string& p) {
    if (p.empty() || fs::path(p).is_absolute() || dir.empty()) return p;
    return (dir / p).lexically_normal().string();
  };
  std::istringstream lines(text);
  std::string line;
  int number = 0;
  std::map<std::string, std::size_t> column;
  std::size_t width = 0;
  std::map<std::string, int> seen;
  while (std::getline(lines, line)) {
    ++number;
    const std::string where = path + ":" + std::to_string(number);
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[line.find_first_not_of(" \t\r")] == '#')
      continue;
    const std::vector<std::string> f = csv_fields(line, where);
    if (column.empty()) {
      for (std::size_t i = 0; i < f.size(); ++i) {
        if (f[i] != "name" && f[i] != "record" && f[i] != "spec" && f[i] != "columns" && f[i] != "validation")
          throw InvalidInput(where + ": unknown column \"" + f[i] +
                             "\" (the columns are name, record, spec, and optionally columns, validation)");
        if (column.count(f[i])) throw InvalidInput(where + ": column \"" + f[i] + "\" appears twice");
        column[f[i]] = i;
      }
      for (const char* needed : {"name", "record", "spec"})
        if (!column.count(needed))
          throw InvalidInput(where + ": the header has no column \"" + needed +
                             "\" (name,record,spec[,columns][,validation])");
      width = f.size();
      continue;
    }
    if (f.size() != width)
      throw InvalidInput(where + ": " + std::to_string(f.size()) + " fields, the header has " +
                         std::to_string(width) + " (quote a field that holds commas)");
    auto field = [&](const char* key) { return column.count(key) ? f[column[key]] : std::string(); };
    FleetRow row;
    row.line = number;
    row.name = field("name");
    if (!valid_name(row.name))
      throw InvalidInput(where + ": field 'name': \"" + row.name +
                         "\" is not a row name (letters, digits, '.', '_', '-'; not starting with '.'; not "
                         "\"summary\" or \"fleet\")");
    if (seen.count(row.name))
      throw InvalidInput(where + ": field 'name': \"" + row.name + "\" is already the name of line " +
                         std::to_string(seen[row.name]));
    seen[row.name] = number;
    for (const char* key : {"record", "spec"})
      if (field(key).empty()) throw InvalidInput(where + ": field '" + key + "' is empty");
    row.record = resolve(field("record"));
    row.spec = resolve(field("spec"));
    row.columns = field("columns");
    row.validation = resolve(field("validation"));
    m.rows.push_back(row);
  }
  if (column.empty()) throw InvalidInput(path + ": empty manifest (expected a header name,record,spec)");
  if (m.rows.empty()) throw InvalidInput(path + ": the manifest has no rows");
  return m;
}

std::string run_fleet_row(const FleetRow& row, const std::string& out, const FleetOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  json o;
  o["name"] = row.name;
  o["status"] = "ok";
  o["message"] = "";
  json warnings = json::array();
  InputLog log;
  std::string result_file, validation_text;
  try {
    LearnJob job;
    job.record = row.record;
    job.spec = row.spec;
    job.columns = row.columns;
    job.threads = options.threads;
    job.batch = options.batch;
    job.budget = options.budget;
    job.seed = options.seed;
    job.version = options.version;
    LearnJobHooks hooks;
    hooks.note = [&warnings](const std::string& line) { warnings.push_back(line); };
    const LearnJobResult learned = run_learn_job(job, hooks);
    result_file = learned.file;
    o["objective"] = learned.objective;
    o["value"] = std::isfinite(learned.value) ? json(learned.value) : json(nullptr);
    o["result_file"] = row.name + ".json";
    if (learned.grey_box) {
      warnings.push_back(
          "not validated: a grey-box result is not a linear model (bomhe validate takes linear ones)");
    } else {
      ValidateJob v;
      v.record = row.validation.empty() ? row.record : row.validation;
      v.columns = row.columns;
      v.model = result_path(out, row.name);
      v.model_text = result_file;
      const ValidateJobResult validated = run_validate_job(v);
      validation_text = validation_file(validated);
      o["fit_percent"] = vector_json(validated.validation.fit_percent);
      o["one_step_rms"] = vector_json(validated.validation.one_step_rms);
      o["simulation_rms"] = vector_json(validated.validation.simulation_rms);
      o["validation_file"] = row.name + ".validation.json";
    }
  } catch (const InvalidInput& e) {
    o["status"] = "failed";
    o["message"] = std::string(result_file.empty() ? "" : "validation: ") + e.what();
  } catch (const std::exception& e) {
    o["status"] = "failed";
    o["message"] = std::string(result_file.empty() ? "" : "validation: ") + "numerical failure: " + e.what();
  }
  o["warnings"] = warnings;
  o["inputs"] = log.paths();
  o["hash"] = row_hash(row, options, log.paths());
  o["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  json wire;
  wire["status"] = o;
  wire["result"] = result_file;
  wire["validation"] = validation_text;
  return wire.dump();
}

FleetSummary run_fleet(const std::string& manifest_path, const std::string& out, const FleetOptions& options,
                       const FleetScheduler& scheduler, bool writer) {
  if (options.shards < 1 || options.shard < 0 || options.shard >= options.shards)
    throw InvalidInput("--shard: " + std::to_string(options.shard + 1) + "/" +
                       std::to_string(options.shards) + " is not a shard i/K with 1 <= i <= K");
  const FleetManifest manifest = read_fleet_manifest(manifest_path);
  auto work = [&](int i) { return run_fleet_row(manifest.rows[static_cast<std::size_t>(i)], out, options); };
  const FleetScheduler run =
      scheduler ? scheduler : FleetScheduler([](const std::vector<int>& order, const auto& w, const auto& d) {
        for (int i : order) d(i, w(i));
      });
  if (!writer) {
    run({}, work, {});
    return {};
  }
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec || !fs::is_directory(out))
    throw FileError(out, 0, "", "cannot create the directory: " + ec.message());
  json names = json::array();
  for (const FleetRow& row : manifest.rows) names.push_back(row.name);
  write_output(out + "/fleet.json",
               json{{"format", "bomhe-fleet"}, {"manifest", manifest_path}, {"rows", names}}.dump(2) + "\n");

  // Pending rows, longest first (the record's size in bytes stands for its length), so that the
  // last rows to start are short ones and no rank idles long at the end.
  std::vector<int> pending;
  std::vector<double> weight(manifest.rows.size(), 1.0);
  int skipped = 0, in_shard = 0;
  for (std::size_t i = 0; i < manifest.rows.size(); ++i) {
    if (static_cast<int>(i % static_cast<std::size_t>(options.shards)) != options.shard) continue;
    ++in_shard;
    const FleetRow& row = manifest.rows[i];
    std::error_code size_ec;
    const auto bytes = fs::file_size(row.record, size_ec);
    weight[i] = size_ec ? 1.0 : static_cast<double>(bytes) + 1.0;
    if (complete(row, out, options))
      ++skipped;
    else
      pending.push_back(static_cast<int>(i));
  }
  std::stable_sort(pending.begin(), pending.end(), [&](int a, int b) {
    return weight[static_cast<std::size_t>(a)] > weight[static_cast<std::size_t>(b)];
  });
  double pending_weight = 0.0;
  for (int i : pending) pending_weight += weight[static_cast<std::size_t>(i)];
  if (!options.quiet)
    std::fprintf(stderr, "fleet: %d rows, %d complete already, %zu to run\n", in_shard, skipped,
                 pending.size());

  const auto start = std::chrono::steady_clock::now();
  int done = 0, failed = 0;
  double done_weight = 0.0;
  run(pending, work, [&](int i, std::string&& wire_text) {
    const FleetRow& row = manifest.rows[static_cast<std::size_t>(i)];
    const json wire = json::parse(wire_text);
    const json& status = wire["status"];
    // The results first, the status last: a kill in between leaves the row incomplete.
    const std::string result = wire.value("result", ""), validation = wire.value("validation", "");
    if (!result.empty()) write_output(result_path(out, row.name), result);
    if (!validation.empty()) write_output(validation_path(out, row.name), validation);
    write_output(status_path(out, row.name), status.dump(2) + "\n");
    ++done;
    if (status.value("status", "") != "ok") ++failed;
    done_weight += weight[static_cast<std::size_t>(i)];
    if (!options.quiet) {
      const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const double eta = done_weight > 0 ? elapsed * (pending_weight - done_weight) / done_weight
                                         : std::numeric_limits<double>::infinity();
      std::fprintf(stderr, "fleet: %d/%zu rows%s  %s %s (%.1f s)  %s  (%s elapsed)\n", done, pending.size(),
                   failed ? (" (" + std::to_string(failed) + " failed)").c_str() : "", row.name.c_str(),
                   status.value("status", "").c_str(), status.value("seconds", 0.0),
                   done == static_cast<int>(pending.size()) ? "done" : ("ETA " + duration(eta)).c_str(),
                   duration(elapsed).c_str());
      std::fflush(stderr);
    }
  });
  if (options.shards > 1) {
    FleetSummary s;
    for (int i = options.shard; i < static_cast<int>(manifest.rows.size()); i += options.shards) {
      const json e = summary_entry(out, manifest.rows[static_cast<std::size_t>(i)].name);
      const std::string st = e.value("status", "missing");
      (st == "ok" ? s.ok : st == "missing" ? s.missing : s.failed)++;
      s.rows.push_back(e);
    }
    s.skipped = skipped;
    return s;
  }
  std::vector<std::string> all;
  for (const FleetRow& row : manifest.rows) all.push_back(row.name);
  return write_summary(out, all, skipped);
}

FleetSummary merge_fleet(const std::string& out) {
  const std::string index = out + "/fleet.json";
  if (!exists(index))
    throw InvalidInput("--merge: " + out + " holds no fleet.json (not the --out of a fleet)");
  const std::optional<json> parsed = read_json_file(index);
  if (!parsed) throw FileError(index, 0, "", "not readable as JSON");
  const json& j = *parsed;
  if (!j.is_object() || !j.contains("rows") || !j["rows"].is_array())
    throw FileError(index, 0, "rows", "expected the list of row names");
  std::vector<std::string> names;
  for (const json& n : j["rows"]) {
    if (!n.is_string() || !valid_name(n.get<std::string>()))
      throw FileError(index, 0, "rows", "not a row name");
    names.push_back(n.get<std::string>());
  }
  return write_summary(out, names, 0);
}

}  // namespace bomhe::io
