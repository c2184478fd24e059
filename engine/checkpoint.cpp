#include "bomhe/engine/checkpoint.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iomanip>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bomhe/models/types.hpp"

namespace bomhe {

namespace {

using nlohmann::json;

constexpr int kFormat = 2;
const char* const kCheckKey = ",\"check\":\"";

std::string fnv1a(const std::string& a, const std::string& b) {
  std::uint64_t h = 1469598103934665603ull;
  for (const std::string* s : {&a, &b})
    for (const unsigned char c : *s) h = (h ^ c) * 1099511628211ull;
  std::ostringstream os;
  os << std::hex << std::setw(16) << std::setfill('0') << h;
  return os.str();
}

json vec_to_json(const Vec& v) { return json(std::vector<double>(v.data(), v.data() + v.size())); }

// Non-finite J values are stored as strings (JSON has no NaN/inf).
json value_to_json(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return v;
}

// Bytes as they can be shown in a message: printable ASCII kept, the rest escaped.
std::string printable(const std::string& s, std::size_t max = 60) {
  std::string out;
  for (std::size_t i = 0; i < s.size() && i < max; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    }
  }
  if (s.size() > max) out += "...";
  return out;
}

// One line's fields, each failure naming the file, line and field.
class LineReader {
 public:
  LineReader(const std::string& path, int line)
      : where_("checkpoint " + path + ":" + std::to_string(line) + ": ") {}
  [[noreturn]] void fail(const std::string& field, const std::string& problem) const {
    throw InvalidInput(where_ + (field.empty() ? "" : "field '" + field + "': ") + problem);
  }
  const json& at(const json& j, const char* key) const {
    const auto it = j.find(key);
    if (it == j.end()) fail(key, "missing");
    return *it;
  }
  double number(const json& j, const char* key) const {
    const json& v = at(j, key);
    if (!v.is_number()) fail(key, "expected a number");
    const double x = v.get<double>();
    if (!std::isfinite(x)) fail(key, "not finite");
    return x;
  }
  double seconds(const json& j, const char* key) const {
    const double x = number(j, key);
    if (x < 0) fail(key, "negative");
    return x;
  }
  // A number, or "nan" / "inf" / "-inf".
  double value(const json& j, const char* key) const {
    const json& v = at(j, key);
    if (v.is_string()) {
      const auto s = v.get<std::string>();
      if (s == "nan") return std::numeric_limits<double>::quiet_NaN();
      if (s == "inf") return std::numeric_limits<double>::infinity();
      if (s == "-inf") return -std::numeric_limits<double>::infinity();
      fail(key, "expected a number, \"nan\", \"inf\" or \"-inf\", got \"" + printable(s) + "\"");
    }
    if (!v.is_number()) fail(key, "expected a number");
    return v.get<double>();
  }
  bool boolean(const json& j, const char* key) const {
    const json& v = at(j, key);
    if (!v.is_boolean()) fail(key, "expected true or false");
    return v.get<bool>();
  }
  Vec vector(const json& j, const char* key) const {
    const json& v = at(j, key);
    if (!v.is_array()) fail(key, "expected an array of numbers");
    Vec out(static_cast<Eigen::Index>(v.size()));
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (!v[i].is_number()) fail(key, "entry " + std::to_string(i + 1) + " is not a number");
      out[static_cast<Eigen::Index>(i)] = v[i].get<double>();
      if (!std::isfinite(out[static_cast<Eigen::Index>(i)]))
        fail(key, "entry " + std::to_string(i + 1) + " is not finite");
    }
    return out;
  }

 private:
  std::string where_;
};

}  // namespace

std::vector<BayesOptEvaluation> parse_checkpoint(const std::string& text, const std::string& path,
                                                 const std::string& fingerprint, const CheckpointBox& box,
                                                 std::size_t* kept_bytes, bool* newline) {
  std::vector<BayesOptEvaluation> out;
  std::size_t pos = 0, kept = 0;
  bool ends_in_newline = true;
  int number = 0, format = 0;
  const Eigen::Index d = box.lo.size();
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const bool last = nl == std::string::npos;
    const std::string line = text.substr(pos, last ? std::string::npos : nl - pos);
    const std::size_t next = last ? text.size() : nl + 1;
    ++number;
    const LineReader in(path, number);
    json j;
    try {
      j = json::parse(line);
    } catch (const json::parse_error& e) {
      // A kill during the write leaves a prefix of a line without its newline: the parser then
      // runs out of input. That line, and only that, is dropped (it is evaluated again).
      if (last && e.byte >= line.size()) break;  // (a blank last line too)
      in.fail("", "not a JSON object (column " + std::to_string(e.byte) + "): " + printable(line));
    } catch (const json::exception&) {
      // Anything else the parser throws, e.g. out_of_range 406 for a number like 2e2222.
      in.fail("", "not a JSON object (a number out of range): " + printable(line));
    }
    if (!j.is_object()) in.fail("", "not a JSON object: " + printable(line));
    if (number == 1) {
      const auto it = j.find("bomhe_checkpoint");
      if (it == j.end()) in.fail("", "not a bomhe checkpoint (no header line)");
      if (!it->is_number_integer() || it->get<long long>() < 1 || it->get<long long>() > kFormat)
        in.fail("bomhe_checkpoint", "unknown checkpoint format " + it->dump() + " (this bomhe reads 1.." +
                                        std::to_string(kFormat) + ")");
      format = static_cast<int>(it->get<long long>());
      const json& f = in.at(j, "fingerprint");
      if (!f.is_string() || f.get<std::string>() != fingerprint)
        in.fail("fingerprint", "written for a different run (record, parametrization or options differ)");
    } else {
      if (format >= 2) {
        const auto c = line.rfind(kCheckKey);
        const json* check = j.contains("check") ? &j["check"] : nullptr;
        if (c == std::string::npos || !check || !check->is_string())
          in.fail("check", "missing (every line of a format-2 checkpoint has its checksum)");
        if (fnv1a(fingerprint, line.substr(0, c) + "}") != check->get<std::string>())
          in.fail("check", "checksum mismatch: the line was changed after it was written");
      }
      BayesOptEvaluation e;
      const json& it = in.at(j, "iteration");
      if (!it.is_number_integer()) in.fail("iteration", "expected an integer, got " + printable(it.dump()));
      const long long iteration = it.get<long long>();
      if (iteration != static_cast<long long>(out.size()))
        in.fail("iteration",
                std::to_string(iteration) + " out of sequence (expected " + std::to_string(out.size()) + ")");
      e.iteration = static_cast<int>(iteration);
      e.x = in.vector(j, "theta");
      if (e.x.size() != d)
        in.fail("theta",
                "has " + std::to_string(e.x.size()) + " entries, the parametrization " + std::to_string(d));
      for (Eigen::Index i = 0; i < d; ++i)
        if (e.x[i] < box.lo[i] || e.x[i] > box.hi[i])
          in.fail("theta", "entry " + std::to_string(i + 1) + " lies outside the search box");
      e.value = in.value(j, "value");
      e.finite = in.boolean(j, "finite");
      if (e.finite != std::isfinite(e.value))
        in.fail("finite", std::string(e.finite ? "true" : "false") + " disagrees with value " +
                              printable(j["value"].dump()));
      e.fit_seconds = in.seconds(j, "fit_seconds");
      e.acquisition_seconds = in.seconds(j, "acquisition_seconds");
      e.evaluation_seconds = in.seconds(j, "evaluation_seconds");
      e.hyperparameters = in.vector(j, "hyperparameters");
      if (e.hyperparameters.size() != 0 && e.hyperparameters.size() != d + 2)
        in.fail("hyperparameters", "expected none or " + std::to_string(d + 2) + " values, got " +
                                       std::to_string(e.hyperparameters.size()));
      e.log_ei = in.value(j, "log_ei");
      e.replaced_duplicate = in.boolean(j, "replaced_duplicate");
      out.push_back(std::move(e));
    }
    kept = next;
    ends_in_newline = !last;
    pos = next;
  }
  if (kept_bytes) *kept_bytes = kept;
  if (newline) *newline = ends_in_newline;
  return out;
}

Checkpoint::Checkpoint(const std::string& path, bool must_exist) : path_(path) {
  const std::string where = "checkpoint " + path + ": ";
  fd_ = ::open(path.c_str(), O_RDWR | O_CLOEXEC | (must_exist ? 0 : O_CREAT), 0666);
  if (fd_ < 0) {
    const int err = errno;
    if (err == EISDIR) throw InvalidInput(where + "is a directory (--checkpoint names a file)");
    throw InvalidInput(where + "cannot open: " + std::strerror(err));
  }
  struct stat st;
  if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd_);
    fd_ = -1;
    throw InvalidInput(where + "not a regular file");
  }
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    if (err != EWOULDBLOCK) {
      ::close(fd_);
      fd_ = -1;
      throw InvalidInput(where + "cannot lock: " + std::strerror(err));
    }
    // The holder's PID comes from the record lock it also holds (below): no file beside the
    // checkpoint is needed, so none can be a user's file. It takes that lock just after flock.
    long pid = 0;
    for (int attempt = 0; attempt < 20 && pid == 0; ++attempt) {
      struct flock probe {};
      probe.l_type = F_WRLCK;
      probe.l_whence = SEEK_SET;
      if (::fcntl(fd_, F_GETLK, &probe) == 0) {
        if (probe.l_type != F_UNLCK)
          pid = probe.l_pid;
        else if (attempt >= 4)
          pid = ::getpid();  // no other process holds it: another run of this process does
      }
      if (pid == 0) ::usleep(10000);
    }
    ::close(fd_);
    fd_ = -1;
    throw InvalidInput(where + "in use by another bomhe run (PID " + (pid ? std::to_string(pid) : "unknown") +
                       "); wait for it to end or use another --checkpoint");
  }
  // A POSIX record lock on the whole file publishes this process's PID to the run refused above
  // (fcntl F_GETLK reports it). The exclusion itself is flock's, which also holds between threads.
  struct flock mark {};
  mark.l_type = F_WRLCK;
  mark.l_whence = SEEK_SET;
  ::fcntl(fd_, F_SETLK, &mark);
}

Checkpoint::~Checkpoint() {
  if (fd_ < 0) return;
  ::close(fd_);  // releases both locks
}

std::vector<BayesOptEvaluation> Checkpoint::read(const std::string& fingerprint, const CheckpointBox& box) {
  std::string text;
  char buf[65536];
  if (::lseek(fd_, 0, SEEK_SET) != 0)
    throw InvalidInput("checkpoint " + path_ + ": cannot read: " + std::strerror(errno));
  for (;;) {
    const ssize_t n = ::read(fd_, buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error("checkpoint " + path_ + ": cannot read: " + std::strerror(errno));
    }
    if (n == 0) break;
    text.append(buf, static_cast<std::size_t>(n));
  }
  auto records = parse_checkpoint(text, path_, fingerprint, box, &kept_, &newline_);
  read_done_ = true;
  return records;
}

namespace {
void write_line(int fd, const std::string& line, const std::string& path) {
  const char* p = line.data();
  std::size_t left = line.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error("checkpoint " + path + ": write failed: " + std::strerror(errno));
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
}
}  // namespace

void Checkpoint::start(const std::string& fingerprint, bool append) {
  fingerprint_ = fingerprint;
  const std::size_t keep = append && read_done_ ? kept_ : 0;
  if (::ftruncate(fd_, static_cast<off_t>(keep)) != 0 || ::lseek(fd_, 0, SEEK_END) < 0)
    throw std::runtime_error("checkpoint " + path_ + ": cannot prepare for writing: " + std::strerror(errno));
  if (keep == 0) {
    write_line(fd_, json{{"bomhe_checkpoint", kFormat}, {"fingerprint", fingerprint}}.dump() + "\n", path_);
  } else if (!newline_) {
    write_line(fd_, "\n", path_);  // a complete last line that lost only its newline
  }
}

void Checkpoint::write(const BayesOptEvaluation& e) {
  json j{{"iteration", e.iteration},
         {"theta", vec_to_json(e.x)},
         {"value", value_to_json(e.value)},
         {"finite", e.finite},
         {"fit_seconds", e.fit_seconds},
         {"acquisition_seconds", e.acquisition_seconds},
         {"evaluation_seconds", e.evaluation_seconds},
         {"hyperparameters", vec_to_json(e.hyperparameters)},
         {"log_ei", value_to_json(e.log_ei)},
         {"replaced_duplicate", e.replaced_duplicate}};
  std::string line = j.dump();
  line.pop_back();  // the closing brace
  line += kCheckKey + fnv1a(fingerprint_, line + "}") + "\"}\n";
  write_line(fd_, line, path_);
}

std::vector<BayesOptEvaluation> read_checkpoint(const std::string& path, const std::string& fingerprint,
                                                const CheckpointBox& box) {
  FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw InvalidInput("checkpoint " + path + ": cannot open: " + std::strerror(errno));
  std::string text;
  char buf[65536];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, n);
  const bool bad = std::ferror(f) != 0;
  std::fclose(f);
  if (bad) throw std::runtime_error("checkpoint " + path + ": cannot read");
  return parse_checkpoint(text, path, fingerprint, box);
}

}  // namespace bomhe
