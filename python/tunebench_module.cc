// The `tunebench` Python module: bring your own tuner (docs/external.md).
//
//   import tunebench
//   run = tunebench.Instance("paper", instance=1, repetition=0, tuner="my-tuner")
//   J = run.evaluate(run.rho0)           # one counted closed-loop experiment
//   run.recommend(x)                     # the point the tuner would hand over now
//   run.write_record("records")          # graded by `tunebench compare --external records`
//
// A thin layer over EvaluationSession (experiments/external/session.h): the same run as the
// `tunebench evaluate` protocol and as a native tuner in `compare`, bit for bit.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <limits>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "experiments/config/config.h"
#include "experiments/external/session.h"
#include "experiments/io/manifest.h"
#include "experiments/suite/problems.h"

namespace py = pybind11;
using tunebench::EvaluationError;
using tunebench::EvaluationSession;
using tunebench::GainVector;

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

GainVector ToGains(const Array& x, const char* what) {
  if (x.ndim() != 1) throw py::value_error(std::string(what) + ": expected a 1-D array of gains");
  GainVector rho(static_cast<Eigen::Index>(x.shape(0)));
  auto r = x.unchecked<1>();
  for (py::ssize_t i = 0; i < x.shape(0); ++i) rho[static_cast<Eigen::Index>(i)] = r(i);
  return rho;
}

Array ToArray(const GainVector& v) {
  Array a(static_cast<py::ssize_t>(v.size()));
  auto w = a.mutable_unchecked<1>();
  for (Eigen::Index i = 0; i < v.size(); ++i) w(i) = v[i];
  return a;
}

py::array_t<bool> LogScale(const tunebench::GainBox& box) {
  py::array_t<bool> a(box.size());
  auto w = a.mutable_unchecked<1>();
  for (int i = 0; i < box.size(); ++i) w(i) = box.is_log(i);
  return a;
}

py::object JsonToPython(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

// tunebench.BudgetExhausted (a RuntimeError): the point was refused because the budget is spent.
struct BudgetExhaustedError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// EvaluationError → ValueError, or BudgetExhausted when the budget is what is missing, or
// RuntimeError for a finished run. Plain C++ exceptions: safe to throw without the GIL
// (pybind11 translates them at the boundary).
template <class F>
auto Call(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const EvaluationError& e) {
    const std::string what = e.what();
    if (what.find("budget") != std::string::npos && (what.find("spent") != std::string::npos ||
                                                      what.find("left") != std::string::npos)) {
      throw BudgetExhaustedError(what);
    }
    if (what.find("finished") != std::string::npos) throw std::runtime_error(what);
    throw py::value_error(what);
  }
}

// One outside tuning run; the Python face of EvaluationSession.
class PyInstance {
 public:
  PyInstance(const std::string& problem, int instance, int repetition, const std::string& tuner,
             py::object budget, std::uint64_t compare_seed, int threads) {
    tunebench::SessionOptions o;
    o.problem = problem;
    o.instance = instance;
    o.repetition = repetition;
    o.tuner = tuner;
    o.budget = budget.is_none() ? 0 : budget.cast<int>();
    o.compare_seed = compare_seed;
    o.threads = threads;
    try {
      session_ = std::make_unique<EvaluationSession>(o);
    } catch (const tunebench::ConfigError& e) {
      throw py::value_error(e.what());
    }
  }

  const tunebench::SessionInfo& info() const { return session_->info(); }

  double Evaluate(const Array& x) {
    const GainVector rho = ToGains(x, "evaluate");
    tunebench::Evaluation e;
    {
      py::gil_scoped_release release;
      e = Call([&] { return session_->Evaluate(rho); });
    }
    last_completed_ = e.ok;
    last_message_ = e.message;
    return e.J;
  }

  Array EvaluateBatch(const py::array_t<double, py::array::c_style | py::array::forcecast>& X) {
    if (X.ndim() != 2) throw py::value_error("evaluate_batch: expected a 2-D array, one point per row");
    std::vector<GainVector> points(static_cast<std::size_t>(X.shape(0)), GainVector(X.shape(1)));
    auto r = X.unchecked<2>();
    for (py::ssize_t i = 0; i < X.shape(0); ++i) {
      for (py::ssize_t k = 0; k < X.shape(1); ++k) points[static_cast<std::size_t>(i)][k] = r(i, k);
    }
    std::vector<tunebench::Evaluation> es;
    {
      py::gil_scoped_release release;
      es = Call([&] { return session_->EvaluateBatch(points); });
    }
    Array J(static_cast<py::ssize_t>(es.size()));
    py::array_t<bool> completed(static_cast<py::ssize_t>(es.size()));
    auto wj = J.mutable_unchecked<1>();
    auto wc = completed.mutable_unchecked<1>();
    for (std::size_t i = 0; i < es.size(); ++i) {
      wj(static_cast<py::ssize_t>(i)) = es[i].J;
      wc(static_cast<py::ssize_t>(i)) = es[i].ok;
    }
    last_batch_completed_ = completed;
    return J;
  }

  void Recommend(const Array& x) {
    const GainVector rho = ToGains(x, "recommend");
    Call([&] {
      session_->Recommend(rho);
      return 0;
    });
  }

  std::string Finish(const std::string& message) { return session_->Finish(message); }
  std::string WriteRecord(const std::string& dir, const std::string& message) {
    try {
      return session_->WriteRecord(dir, message);
    } catch (const std::exception& e) {
      throw py::value_error(e.what());
    }
  }

  EvaluationSession& session() { return *session_; }
  bool last_completed() const { return last_completed_; }
  const std::string& last_message() const { return last_message_; }
  py::object last_batch_completed() const { return last_batch_completed_; }

 private:
 private:
  std::unique_ptr<EvaluationSession> session_;
  bool last_completed_ = true;
  std::string last_message_;
  py::object last_batch_completed_ = py::none();
};


py::list Problems() {
  py::list out;
  for (const tunebench::BenchmarkProblem& p : tunebench::BenchmarkProblems()) {
    py::dict d;
    d["name"] = p.name;
    d["id"] = tunebench::ProblemId(p.name);
    d["base"] = p.base;
    d["dimension"] = p.dimension;
    d["noise_sigma"] = p.noise_sigma;
    d["optimum_on_bound"] = p.optimum_on_bound;
    d["description"] = p.description;
    out.append(d);
  }
  return out;
}

}  // namespace

PYBIND11_MODULE(tunebench, m) {
  m.doc() = R"(tunebench: benchmark your own tuner on tunebench's suite of controller-tuning problems.

Each suite problem (`problems()`) comes in seeded instances; `Instance(problem, instance,
repetition, tuner)` is one counted tuning run on one of them — the run `tunebench compare` would
make for a native tuner: the same start rho0, budget, noise streams and grading, bit for bit.

    import tunebench
    run = tunebench.Instance("paper", instance=1, repetition=0, tuner="my-nelder-mead")
    J = run.evaluate(run.rho0)      # one closed-loop experiment (counted; noisy if the problem is)
    run.recommend(best_x)           # the gains you would hand over now (not an experiment)
    run.write_record("records")     # -> records/my-nelder-mead/paper-i1-r0.run.json

then `tunebench compare --problems paper --instances 1 --external records` grades it beside the
native tuners (or `--against-archive`, against the shipped archive of their runs).

The contract: every evaluated point is one experiment, up to `budget`; a refused point (wrong
length, NaN, outside [lower, upper], budget spent) raises and is not counted. Points are taken
as given, never projected onto the box. The noise-free J, J* and rho* stay hidden: they are
written into the record only. Use `from_search` / `to_search` for the log coordinates the native
tuners search in (the same exp/log bits).)";

  py::register_exception<BudgetExhaustedError>(m, "BudgetExhausted", PyExc_RuntimeError);

  m.def("problems", &Problems, "Every problem of the suite: a list of dicts (name, id, base, dimension, "
                               "noise_sigma, optimum_on_bound, description).");
  m.def("version", [] { return JsonToPython(tunebench::BuildInfo()); },
        "The build: tunebench version, git commit, compiler and dependency versions (a dict).");

  py::class_<PyInstance>(m, "Instance", R"(One counted tuning run on a suite instance.

Instance(problem, instance=1, repetition=0, tuner="external", budget=None, compare_seed=0, threads=0)

problem      a suite problem name (tunebench.problems())
instance     the instance, >= 1 (the default suite grades 1-5)
repetition   which of the study's starts (0, 1, ...): rho0 and the noise streams
tuner        the name the run is graded under (letters, digits, . _ + -)
budget       experiments of the run; None: the default suite's (50 x the number of gains)
compare_seed compare.seed of the study it will be graded in (0 as in the suite)
threads      workers of evaluate_batch (0: every core); results do not depend on it

Raises ValueError for an unknown problem or bad options.)")
      .def(py::init<const std::string&, int, int, const std::string&, py::object, std::uint64_t, int>(),
           py::arg("problem"), py::arg("instance") = 1, py::arg("repetition") = 0, py::arg("tuner") = "external",
           py::arg("budget") = py::none(), py::arg("compare_seed") = 0, py::arg("threads") = 0)
      .def("evaluate", &PyInstance::Evaluate, py::arg("x"),
           "One experiment at gains x (1-D, length dimension, inside [lower, upper]); returns the measured J "
           "(inf when the experiment did not complete: see last_completed, last_message). Raises ValueError for a "
           "bad point, BudgetExhausted when the budget is spent; nothing is counted then.")
      .def("evaluate_batch", &PyInstance::EvaluateBatch, py::arg("X"),
           "Experiments at every row of X (n x dimension) on the instance's threads, as n calls of evaluate in "
           "order (same bits); returns the n measured J. Every row is checked first: one bad row, or more rows "
           "than experiments left, refuses the whole batch. last_batch_completed holds the rows' status.")
      .def("recommend", &PyInstance::Recommend, py::arg("x"),
           "The gains the tuner would hand over now (checked like a point; not an experiment). Without a "
           "recommendation, the best measured point is the run's recommendation.")
      .def("finish", &PyInstance::Finish, py::arg("message") = "",
           "Ends the run (idempotent): no more evaluations. Returns its run record as a JSON line.")
      .def("write_record", &PyInstance::WriteRecord, py::arg("dir"), py::arg("message") = "",
           "Finishes the run and writes its record to dir/<tuner>/<problem>-i<instance>-r<repetition>.run.json "
           "(atomically; never through a symbolic link); returns the path.")
      .def("to_search",
           [](PyInstance& self, const Array& rho, bool log) { return ToArray(self.session().ToSearch(ToGains(rho, "to_search"), log)); },
           py::arg("rho"), py::arg("log") = true,
           "Search coordinates of gains: log(rho_i) for log-scale gains when log, else rho_i (glibc's log, as the "
           "native tuners form them).")
      .def("from_search",
           [](PyInstance& self, const Array& x, bool log) { return ToArray(self.session().FromSearch(ToGains(x, "from_search"), log)); },
           py::arg("x"), py::arg("log") = true,
           "Gains of search coordinates (exp for log-scale gains when log), projected onto the box: the very "
           "bits a native tuner would evaluate.")
      .def("__enter__", [](PyInstance& self) -> PyInstance& { return self; }, py::return_value_policy::reference)
      .def("__exit__", [](PyInstance& self, py::object, py::object, py::object) { self.Finish(""); })
      .def_property_readonly("problem", [](PyInstance& s) { return s.info().problem; })
      .def_property_readonly("instance", [](PyInstance& s) { return s.info().instance; })
      .def_property_readonly("repetition", [](PyInstance& s) { return s.info().repetition; })
      .def_property_readonly("dimension", [](PyInstance& s) { return s.info().dimension; }, "number of gains")
      .def_property_readonly("budget", [](PyInstance& s) { return s.info().budget; }, "experiments of the run")
      .def_property_readonly("names", [](PyInstance& s) { return s.info().names; }, "the gains' names")
      .def_property_readonly("units", [](PyInstance& s) { return s.info().units; }, "the gains' units")
      .def_property_readonly("lower", [](PyInstance& s) { return ToArray(s.info().box.lower); }, "the box's lower bounds")
      .def_property_readonly("upper", [](PyInstance& s) { return ToArray(s.info().box.upper); }, "the box's upper bounds")
      .def_property_readonly("log_scale", [](PyInstance& s) { return LogScale(s.info().box); },
                             "which gains the native tuners search in log coordinates")
      .def_property_readonly("start_lower", [](PyInstance& s) { return ToArray(s.info().start.lower); },
                             "lower corner of the box the study's starts are drawn in")
      .def_property_readonly("start_upper", [](PyInstance& s) { return ToArray(s.info().start.upper); },
                             "upper corner of the box the study's starts are drawn in")
      .def_property_readonly("rho0", [](PyInstance& s) { return ToArray(s.info().rho0); },
                             "this repetition's start (the native tuners start here)")
      .def_property_readonly("seed", [](PyInstance& s) { return s.info().seed; },
                             "the seed a native tuner gets for this run (for a stochastic tuner of yours)")
      .def_property_readonly("lam", [](PyInstance& s) { return s.info().lambda; }, "λ of the cost J")
      .def_property_readonly("noise_sigma", [](PyInstance& s) { return s.info().noise_sigma; },
                             "measurement noise σ on y and ẏ (0: noise-free)")
      .def_property_readonly("noisy", [](PyInstance& s) { return s.info().noisy; })
      .def_property_readonly("used", [](PyInstance& s) { return s.session().experiments_used(); }, "experiments run")
      .def_property_readonly("left", [](PyInstance& s) { return s.session().experiments_left(); }, "experiments left")
      .def_property_readonly("finished", [](PyInstance& s) { return s.session().finished(); })
      .def_property_readonly("last_completed", &PyInstance::last_completed,
                             "whether the last evaluate's experiment completed")
      .def_property_readonly("last_message", &PyInstance::last_message, "why it did not, if it did not")
      .def_property_readonly("last_batch_completed", &PyInstance::last_batch_completed,
                             "per row of the last evaluate_batch: whether its experiment completed")
      .def_property_readonly("info", [](PyInstance& s) { return JsonToPython(tunebench::SessionInfoJson(s.info())); },
                             "everything above as a dict (what `tunebench instance --json` prints)")
      .def("__repr__", [](PyInstance& s) {
        return "<tunebench.Instance " + s.info().problem + " instance " + std::to_string(s.info().instance) +
               " repetition " + std::to_string(s.info().repetition) + ", " + std::to_string(s.session().experiments_used()) +
               "/" + std::to_string(s.info().budget) + " experiments>";
      });
}
