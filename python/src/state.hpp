#pragma once
// Pickling and deep copies of the Python objects through a JSON form: every number at full
// precision (NaN and ±inf as "nan", "inf", "-inf"), so an unpickled object equals the original
// bit for bit. Bad state text raises ValueError naming the class.

#include <memory>
#include <string>

#include "bomhe/models/linear_model.hpp"
#include "bomhe/models/types.hpp"
#include "results.hpp"

namespace bomhe::python {

std::string state_of(const LinearModel& m);
std::shared_ptr<LinearModel> linear_model_from_state(const std::string& text);
std::string state_of(const Record& r);
std::shared_ptr<Record> record_from_state(const std::string& text);
std::string state_of(const Estimate& e);
std::shared_ptr<Estimate> estimate_from_state(const std::string& text);
// `file`: the result file's text (what save() writes), kept in the state.
std::string state_of(const Learned& l, const std::string& file);
std::shared_ptr<Learned> learned_from_state(const std::string& text);
std::string state_of(const Identified& i);
std::shared_ptr<Identified> identified_from_state(const std::string& text);
std::string state_of(const Validated& v);
std::shared_ptr<Validated> validated_from_state(const std::string& text);

}  // namespace bomhe::python
