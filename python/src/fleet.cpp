#include "fleet.hpp"

#include <pybind11/stl.h>

#include <optional>
#include <string>

#include "io/fleet.hpp"
#include "io/run_files.hpp"

namespace py = pybind11;

namespace bomhe::python {

void bind_fleet(py::module_& mod) {
  mod.def(
      "fleet",
      [](const std::string& manifest, const std::string& out, int threads, int batch, int budget,
         std::optional<std::uint64_t> seed, int shard, int shards, bool quiet, bool merge) {
        io::FleetSummary s;
        {
          py::gil_scoped_release release;
          io::RunScope run;  // one run of the output rule (io/run_files.hpp)
          if (merge) {
            s = io::merge_fleet(out);
          } else {
            io::FleetOptions o;
            o.threads = threads;
            o.batch = batch;
            o.budget = budget;
            o.seed = seed;
            o.shard = shard;
            o.shards = shards;
            o.quiet = quiet;
            o.version = BOMHE_VERSION;
            s = io::run_fleet(manifest, out, o);
          }
        }
        py::dict d;
        d["rows"] = py::module_::import("json").attr("loads")(s.rows.dump());
        d["ok"] = s.ok;
        d["failed"] = s.failed;
        d["missing"] = s.missing;
        d["skipped"] = s.skipped;
        return d;
      },
      py::arg("manifest"), py::arg("out"), py::arg("threads") = 0, py::arg("batch") = 0,
      py::arg("budget") = 0, py::arg("seed") = py::none(), py::arg("shard") = 0, py::arg("shards") = 1,
      py::arg("quiet") = false, py::arg("merge") = false);
}

}  // namespace bomhe::python
