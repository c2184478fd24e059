// bomhe select: model choice on the estimation record alone (docs/learning-from-data.md, "Choosing
// the order and the objective"). Every order × objective is learned from the subspace start in
// observable canonical form, judged by what `validate` says of it, and the choice made by BIC or by a
// held-out tail of the estimation record; the table is printed and the chosen model written.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "bomhe/engine/bomhe_learner.hpp"
#include "bomhe/engine/model_validation.hpp"
#include "commands.hpp"
#include "io/atomic_file.hpp"
#include "io/learn_spec.hpp"
#include "io/record_csv.hpp"
#include "io/result_json.hpp"
#include "io/run_files.hpp"
#include "support.hpp"

namespace bomhe::cli {

namespace {

struct SelectArgs {
  std::string record, columns, orders = "1-6", objectives = "prediction-error,simulation,likelihood";
  std::string criterion = "bic", output, table;
  double holdout = 0.25;
  int budget = 40;
  bool no_offset = false;
};

int parse_positive(const std::string& text, const std::string& what) {
  std::size_t used = 0;
  int n = 0;
  try {
    n = std::stoi(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || n < 1 || n > 200)
    throw InvalidInput(what + ": expected an order in 1..200, got \"" + text + "\"");
  return n;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string part; std::getline(ss, part, sep);) out.push_back(part);
  return out;
}

// "1-6" or "2,3,5".
std::vector<int> parse_orders(const std::string& text) {
  std::vector<int> out;
  const auto dash = text.find('-');
  if (dash != std::string::npos) {
    const int lo = parse_positive(text.substr(0, dash), "--orders"),
              hi = parse_positive(text.substr(dash + 1), "--orders");
    if (lo > hi) throw InvalidInput("--orders: " + text + " is an empty range");
    for (int n = lo; n <= hi; ++n) out.push_back(n);
  } else {
    for (const std::string& p : split(text, ',')) out.push_back(parse_positive(p, "--orders"));
  }
  if (out.empty()) throw InvalidInput("--orders: no order given");
  return out;
}

std::vector<LearnObjective> parse_objectives(const std::string& text) {
  std::vector<LearnObjective> out;
  for (const std::string& p : split(text, ',')) {
    bool found = false;
    for (LearnObjective o : {LearnObjective::prediction_error, LearnObjective::simulation,
                             LearnObjective::likelihood, LearnObjective::mhe_cost})
      if (p == learn_objective_name(o)) {
        out.push_back(o);
        found = true;
      }
    if (!found)
      throw InvalidInput(
          "--objectives: expected prediction-error, simulation, likelihood or mhe-cost, got \"" + p + "\"");
  }
  if (out.empty()) throw InvalidInput("--objectives: no objective given");
  return out;
}

// Samples [begin, end) of a record.
Record slice(const Record& r, Eigen::Index begin, Eigen::Index end) {
  Record out;
  if (r.t.size()) out.t = r.t.segment(begin, end - begin);
  out.u = r.u.middleCols(begin, end - begin);
  out.y = r.y.middleCols(begin, end - begin);
  if (r.has_truth()) out.x = r.x.middleCols(begin, end - begin);
  return out;
}

// The learn spec of one candidate: the subspace start of order n in canonical form.
std::string spec_text(int n, int nu, int ny, LearnObjective objective, bool offset, int budget) {
  nlohmann::json base;
  base["A"] = std::vector<std::vector<double>>(static_cast<std::size_t>(n), std::vector<double>(n, 0.0));
  if (nu > 0)
    base["B"] = std::vector<std::vector<double>>(static_cast<std::size_t>(n), std::vector<double>(nu, 0.0));
  base["C"] = std::vector<std::vector<double>>(static_cast<std::size_t>(ny), std::vector<double>(n, 0.0));
  // The weights only fill the spec: the identified model brings its own (prepare_learn).
  base["Q"] = 1.0;
  base["R"] = 1.0;
  base["P0"] = 1.0;
  nlohmann::json j = {{"base", base},          {"free", "observable-canonical"},
                      {"initial", "subspace"}, {"objective", learn_objective_name(objective)},
                      {"offset", offset},      {"budget", budget}};
  return j.dump();
}

struct Learned {
  LearnResult result;
  LearnerOptions options;
  std::vector<std::string> names;
};

Learned learn_candidate(const Record& record, int n, LearnObjective objective, const SelectArgs& a) {
  io::LearnSpec spec =
      io::parse_learn_spec(spec_text(n, record.nu(), record.ny(), objective, !a.no_offset, a.budget),
                           "select (order " + std::to_string(n) + ")");
  io::LearnSetup setup = io::prepare_learn(spec, record, "select (order " + std::to_string(n) + ")");
  BomheLearner learner(setup.param, setup.options);
  Learned out{learner.learn(record), setup.options, {}};
  for (int i = 0; i < setup.param.dimension(); ++i) out.names.push_back(setup.param.describe(i));
  return out;
}

// Free parameters of a candidate: its θ and, where the objective does not count it, x0.
int parameter_count(const LearnResult& r) {
  const bool error =
      r.objective == LearnObjective::prediction_error || r.objective == LearnObjective::simulation;
  return error ? r.parameters : r.parameters + r.model->nx();
}

ValidationResult validate_candidate(const Learned& l, const Record& record) {
  ValidationOptions vo;
  vo.Q = l.result.Q.size() ? l.result.Q : l.options.mhe.Q;
  vo.R = l.result.R.size() ? l.result.R : l.options.mhe.R;
  vo.P0 = l.options.mhe.P0;
  vo.K = l.result.K;
  vo.max_lag = std::min(25, record.samples() - 1);
  vo.parameters = parameter_count(l.result);
  return validate_model(*l.result.model, record, vo);
}

struct Row {
  int order = 0;
  LearnObjective objective = LearnObjective::likelihood;
  bool ok = false;
  std::string error;
  int parameters = 0;
  double nll = NAN, aic = NAN, bic = NAN, one_step = NAN, simulation = NAN, fit = NAN, whiteness = NAN;
  double held_out = NAN;             // −log L on the held-out tail
  double held_out_simulation = NAN;  // simulation RMS on the held-out tail (outputs' root mean square)
};

double root_mean_square(const Vec& v) { return std::sqrt(v.squaredNorm() / static_cast<double>(v.size())); }

void fill(Row& row, const ValidationResult& v) {
  row.parameters = v.parameters;
  row.nll = -v.log_likelihood;
  row.aic = v.aic;
  row.bic = v.bic;
  row.one_step = root_mean_square(v.one_step_rms);
  row.simulation = root_mean_square(v.simulation_rms);
  row.fit = v.fit_percent.mean();
  row.whiteness = v.whiteness_fraction_inside.mean();
}

std::string number(double v, int precision = 6) {
  if (!std::isfinite(v)) return "-";
  std::ostringstream os;
  os.precision(precision);
  os << v;
  return os.str();
}

}  // namespace

Command add_select(CLI::App& parent) {
  auto a = std::make_shared<SelectArgs>();
  CLI::App* app = parent.add_subcommand(
      "select", "Choose the order and the objective on the estimation record (BIC or a held-out tail)");
  app->add_option("--record", a->record,
                  "CSV record (t,u1..,y1..) or MATLAB .mat file: the estimation record")
      ->required();
  app->add_option("--columns", a->columns,
                  "Record columns by role, e.g. t=t_s,u=u_V,y=y_V (repeat u=, y=, x=)");
  app->add_option("--orders", a->orders, "Orders to try: a range 1-6 or a list 2,3,5")->capture_default_str();
  app->add_option("--objectives", a->objectives,
                  "Objectives to try (comma-separated): prediction-error, simulation, likelihood, mhe-cost")
      ->capture_default_str();
  app->add_option("--criterion", a->criterion,
                  "bic (learned on the whole record), holdout (learned on the head, −log L of the tail) or "
                  "holdout-simulation (the tail's simulation RMS)")
      ->check(CLI::IsMember({"bic", "holdout", "holdout-simulation"}))
      ->capture_default_str();
  app->add_option("--holdout", a->holdout, "Fraction of the record held out at its end (holdout)")
      ->check(CLI::Range(0.05, 0.5))
      ->capture_default_str();
  app->add_option("--budget", a->budget, "BO evaluations of the likelihood and mhe-cost candidates")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app->add_flag("--no-offset", a->no_offset, "Learn without the offset c");
  app->add_option("--table", a->table, "Also write the table (CSV)");
  app->add_option("-o,--output", a->output, "The chosen model (a learn result, JSON)")->required();

  return {
      app, [a]() {
        const Record record = io::read_record(a->record, a->columns);
        if (!record.y.array().isFinite().any())
          throw InvalidInput(a->record + ": no observed output (every y is missing)");
        const std::vector<int> orders = parse_orders(a->orders);
        const std::vector<LearnObjective> objectives = parse_objectives(a->objectives);
        io::claim_output(a->output, "-o");
        if (!a->table.empty()) io::claim_output(a->table, "--table");
        const bool holdout = a->criterion != "bic";
        // The criterion: BIC on the whole record, or the held-out tail's −log L or simulation RMS.
        const auto score_of = [&](const Row& r) {
          return a->criterion == "bic"       ? r.bic
                 : a->criterion == "holdout" ? r.held_out
                                             : r.held_out_simulation;
        };
        const Eigen::Index T = record.samples();
        const Eigen::Index head = holdout ? static_cast<Eigen::Index>(std::floor((1.0 - a->holdout) * T)) : T;
        const Record learn_on = holdout ? slice(record, 0, head) : record;
        const Record tail = holdout ? slice(record, head, T) : Record();

        std::vector<Row> rows;
        int best = -1;
        for (int n : orders)
          for (LearnObjective o : objectives) {
            Row row;
            row.order = n;
            row.objective = o;
            try {
              const Learned l = learn_candidate(learn_on, n, o, *a);
              fill(row, validate_candidate(l, learn_on));
              if (holdout) {
                const ValidationResult vt = validate_candidate(l, tail);
                row.held_out = -vt.log_likelihood;
                row.held_out_simulation = root_mean_square(vt.simulation_rms);
              }
              row.ok = std::isfinite(score_of(row));
              if (!row.ok) row.error = "not finite";
            } catch (const std::exception& e) {  // InvalidInput (the order does not fit) or NumericalFailure
              row.error = e.what();
            }
            if (!row.error.empty())
              std::fprintf(stderr, "select: order %d, %s: %s\n", n, learn_objective_name(o),
                           row.error.c_str());
            rows.push_back(row);
            if (row.ok && (best < 0 || score_of(row) < score_of(rows[static_cast<std::size_t>(best)])))
              best = static_cast<int>(rows.size()) - 1;
          }
        if (best < 0) throw NumericalFailure("select: no candidate could be learned (the reasons above)");

        // The table (metrics on the record the candidates were learned on; means over the outputs).
        std::ostringstream table, csv;
        table << "order  objective         params      -log L         AIC         BIC    1-step  simulation"
                 "    fit %  white"
              << (holdout ? "  held-out -log L  sim RMS" : "") << "\n";
        csv << "order,objective,parameters,neg_log_likelihood,aic,bic,one_step_rms,simulation_rms,"
               "fit_percent,whiteness"
            << (holdout ? ",held_out_neg_log_likelihood,held_out_simulation_rms" : "") << "\n";
        for (std::size_t i = 0; i < rows.size(); ++i) {
          const Row& r = rows[i];
          char line[256];
          std::snprintf(line, sizeof line, "%5d  %-16s %7s %11s %11s %11s %9s %11s %8s %6s", r.order,
                        learn_objective_name(r.objective), r.ok ? std::to_string(r.parameters).c_str() : "-",
                        number(r.nll, 7).c_str(), number(r.aic, 7).c_str(), number(r.bic, 7).c_str(),
                        number(r.one_step, 4).c_str(), number(r.simulation, 4).c_str(),
                        number(r.fit, 4).c_str(), number(r.whiteness, 2).c_str());
          table << line
                << (holdout ? "  " + number(r.held_out, 7) + "  " + number(r.held_out_simulation, 4) : "")
                << (static_cast<int>(i) == best ? "  <- chosen" : "") << "\n";
          csv << r.order << "," << learn_objective_name(r.objective) << "," << (r.ok ? r.parameters : 0)
              << "," << number(r.nll, 12) << "," << number(r.aic, 12) << "," << number(r.bic, 12) << ","
              << number(r.one_step, 12) << "," << number(r.simulation, 12) << "," << number(r.fit, 12) << ","
              << number(r.whiteness, 12)
              << (holdout ? "," + number(r.held_out, 12) + "," + number(r.held_out_simulation, 12) : "")
              << "\n";
        }
        const Row& chosen = rows[static_cast<std::size_t>(best)];
        // The chosen candidate, learned on the whole record (with holdout it saw only the head).
        const Learned l = learn_candidate(record, chosen.order, chosen.objective, *a);
        io::write_learn_result(a->output, l.result, l.options, l.names, record, std::nullopt, BOMHE_VERSION);
        if (!a->table.empty()) io::write_output(a->table, csv.str());
        std::cout << "select on " << a->record << " (" << T << " samples"
                  << (holdout ? "; learned on the first " + std::to_string(head) + ", held out " +
                                    std::to_string(T - head)
                              : "")
                  << ")\n"
                  << table.str() << "chosen: order " << chosen.order << ", "
                  << learn_objective_name(chosen.objective) << " (the smallest "
                  << (a->criterion == "bic"       ? "BIC"
                      : a->criterion == "holdout" ? "held-out −log L"
                                                  : "held-out simulation RMS")
                  << ")\nmodel -> " << a->output << "\n";
        if (!a->table.empty()) std::cout << "table -> " << a->table << "\n";
        return 0;
      }};
}

}  // namespace bomhe::cli
