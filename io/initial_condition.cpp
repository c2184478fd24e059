#include "io/initial_condition.hpp"

#include <cmath>
#include <sstream>

#include "bomhe/engine/initial_state.hpp"
#include "bomhe/models/validation.hpp"
#include "io/number_format.hpp"

namespace bomhe::io {

namespace {

std::vector<double> numbers(const std::string& text, const std::string& option) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto x = parse_number(trim(item));
    if (!x || !std::isfinite(*x))
      throw InvalidInput(option + ": \"" + std::string(trim(item)) + "\" is not a finite number");
    v.push_back(*x);
  }
  if (v.empty() || text.back() == ',')
    throw InvalidInput(option + ": expected a comma-separated list of numbers");
  return v;
}

}  // namespace

InitialCondition resolve_initial_condition(const InitialOptions& o, const ModelFile& m, const Record& record,
                                           const std::string& model_file) {
  return resolve_initial_condition(o, m.model->nx(), m.mhe, m.P0_diffuse, record, model_file);
}

InitialCondition resolve_initial_condition(const InitialOptions& o, int nx, const MheOptions& mhe,
                                           bool P0_diffuse, const Record& record,
                                           const std::string& model_file) {
  InitialCondition ic;
  if (o.x0_value.size()) {
    if (o.x0_value.size() != nx)
      throw InvalidInput(o.x0_option + ": expected " + std::to_string(nx) + " numbers (one per state of " +
                         model_file + "), got " + std::to_string(o.x0_value.size()));
    require_finite(o.x0_value, o.x0_option);
    ic.x0 = o.x0_value;
  } else if (o.x0 == "model") {
    ic.x0 = mhe.x0.size() ? mhe.x0 : Vec::Zero(nx);
  } else if (o.x0 != "estimate") {
    const auto v = numbers(o.x0, o.x0_option);
    if (static_cast<int>(v.size()) != nx)
      throw InvalidInput(o.x0_option + ": expected " + std::to_string(nx) + " numbers (one per state of " +
                         model_file + "), got " + std::to_string(v.size()));
    ic.x0 = Eigen::Map<const Vec>(v.data(), nx);
  }
  if (o.P0_value.size()) {
    ic.P0 = o.P0_value;
  } else if (o.P0 == "diffuse" || (o.P0 == "model" && P0_diffuse)) {
    ic.P0 = diffuse_covariance(nx, record.y);
    ic.P0_diffuse = true;
  } else if (o.P0 == "model") {
    ic.P0 = mhe.P0;
  } else {
    const auto v = numbers(o.P0, o.P0_option);
    if (v.size() == 1) {
      ic.P0 = v[0] * Mat::Identity(nx, nx);
    } else if (static_cast<int>(v.size()) == nx) {
      ic.P0 = Eigen::Map<const Vec>(v.data(), nx).asDiagonal();
    } else {
      throw InvalidInput(o.P0_option + ": expected one number (k*I) or " + std::to_string(nx) +
                         " (the diagonal), got " + std::to_string(v.size()));
    }
    for (double p : v)
      if (!(p > 0.0)) throw InvalidInput(o.P0_option + ": not positive definite (every entry must be > 0)");
  }
  require_spd(ic.P0, "P0", nx);
  return ic;
}

Vec resolved_x0(const InitialCondition& ic, const LinearModel& model, const Record& record, const Mat& Q,
                const Mat& R) {
  return ic.x0.size() ? ic.x0 : smoothed_initial_state(model, record.u, record.y, Q, R);
}

std::string InitialCondition::describe() const {
  std::ostringstream os;
  os << (x0.size() ? "x0 given" : "x0 estimated for the record") << ", P0 ";
  if (P0_diffuse)
    os << "diffuse (exact for the Kalman filter; " << format_number(P0(0, 0)) << " I for MHE)";
  else
    os << "trace " << format_number(P0.trace());
  return os.str();
}

}  // namespace bomhe::io
