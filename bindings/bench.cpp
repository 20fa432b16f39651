// _core.bench_controller / _core.allocation_count: replay recorded problems through a controller
// and time each compute() call (the Python side: python/dcmpc/experiments/bench.py).
//
// All problems are converted to ControllerInput + HorizonReference before timing, into storage
// allocated up front; the timed region is compute() alone (std::chrono::steady_clock); for an
// NmpcController it is prepare() (with the previous problem's DCM error, as before a measurement)
// and feedback() (the measured one), timed apart: the same commands as compute(). Heap
// allocations per call are counted when libdcmpc_alloc_counter.so is preloaded
// (bindings/alloc_counter.cpp; found with dlsym at run time), else reported as -1.
#include <nanobind/nanobind.h>
#include <nanobind/eigen/dense.h>
#include <nanobind/ndarray.h>

#include "dcmpc/controllers/controller.hpp"
#include "dcmpc/controllers/nmpc/nmpc_controller.hpp"

#include <dlfcn.h>

#include <chrono>
#include <cstdint>
#include <vector>

namespace nb = nanobind;
using namespace nb::literals;

/// Reads one problem (a bound ControllerInput or a problem dict; module.cpp's read_problem).
using ReadProblem = void (*)(nb::handle, dcmpc::ControllerInput&, dcmpc::HorizonReference&);

namespace {

using CountFn = long (*)();

CountFn alloc_counter() {
  return reinterpret_cast<CountFn>(dlsym(RTLD_DEFAULT, "dcmpc_alloc_count"));
}

template <typename T>
nb::ndarray<nb::numpy, T, nb::ndim<2>> to_array(std::vector<T>&& v, size_t rows, size_t cols) {
  auto* heap = new std::vector<T>(std::move(v));
  nb::capsule owner(heap, [](void* p) noexcept { delete static_cast<std::vector<T>*>(p); });
  return nb::ndarray<nb::numpy, T, nb::ndim<2>>(heap->data(), {rows, cols}, owner);
}

}  // namespace

void dcmpc_register_bench(nb::module_& m, ReadProblem read_problem) {
  m.def(
      "bench_controller",
      [read_problem](dcmpc::Controller& controller, const nb::list& problems, int repeats, bool reset) {
        if (repeats < 1) throw nb::value_error("repeats: must be >= 1");
        const size_t n = nb::len(problems);
        std::vector<dcmpc::ControllerInput> inputs(n);
        std::vector<dcmpc::HorizonReference> horizons(n);  // inputs[k].horizon points into this
        for (size_t k = 0; k < n; ++k) read_problem(nb::object(problems[k]), inputs[k], horizons[k]);
        // the recording NMPC's disturbance estimate per problem (key "disturbance_estimate" of a problem
        // dict, RecordedProblem::disturbance_estimate): given back before each replayed call, since the
        // replayed problems are not one control period apart (the estimator would read their DCM jump
        // as a disturbance)
        std::vector<dcmpc::Vec2> estimates(n, dcmpc::Vec2::Zero());
        std::vector<char> has_estimate(n, 0);
        for (size_t k = 0; k < n; ++k) {
          nb::handle pk = problems[k];
          if (nb::isinstance<nb::dict>(pk) && nb::borrow<nb::dict>(pk).contains("disturbance_estimate")) {
            estimates[k] = nb::cast<Eigen::Vector2d>(nb::borrow<nb::dict>(pk)["disturbance_estimate"]);
            has_estimate[k] = 1;
          }
        }
        const size_t total = n * static_cast<size_t>(repeats);
        std::vector<double> time_us(total), prepare_us(total, 0.0), feedback_us(total, 0.0);
        auto* nmpc = dynamic_cast<dcmpc::NmpcController*>(&controller);
        std::vector<std::int32_t> sqp(total), qp(total), status(total);
        std::vector<std::int64_t> allocations(total, -1);
        const CountFn count = alloc_counter();
        {
          nb::gil_scoped_release release;
          dcmpc::ControllerOutput out;
          dcmpc::ControllerInput staged;
          for (int r = 0; r < repeats; ++r) {
            if (reset) controller.reset();  // every repeat replays the same warm-started sequence
            for (size_t k = 0; k < n; ++k) {
              const size_t idx = static_cast<size_t>(r) * n + k;
              if (nmpc) {
                staged = inputs[k];
                staged.dcm_error = inputs[k > 0 ? k - 1 : 0].dcm_error;  // known before the measurement
                if (has_estimate[k]) nmpc->set_disturbance_estimate(estimates[k]);
              }
              const long c0 = count ? count() : 0;
              const auto t0 = std::chrono::steady_clock::now();
              auto t1 = t0;
              if (nmpc) {
                nmpc->prepare(staged);
                t1 = std::chrono::steady_clock::now();
                nmpc->feedback(inputs[k].dcm_error, out);
              } else {
                controller.compute(inputs[k], out);
              }
              const auto t2 = std::chrono::steady_clock::now();
              const long c1 = count ? count() : 0;
              time_us[idx] = std::chrono::duration<double, std::micro>(t2 - t0).count();
              if (nmpc) {
                prepare_us[idx] = std::chrono::duration<double, std::micro>(t1 - t0).count();
                feedback_us[idx] = std::chrono::duration<double, std::micro>(t2 - t1).count();
              }
              sqp[idx] = out.sqp_iterations;
              qp[idx] = out.qp_iterations;
              status[idx] = static_cast<std::int32_t>(out.status);
              if (count) allocations[idx] = c1 - c0;
            }
          }
        }
        const size_t R = static_cast<size_t>(repeats);
        nb::dict d;
        d["time_us"] = to_array(std::move(time_us), R, n);
        d["split"] = nmpc != nullptr;
        d["prepare_us"] = to_array(std::move(prepare_us), R, n);
        d["feedback_us"] = to_array(std::move(feedback_us), R, n);
        d["sqp_iterations"] = to_array(std::move(sqp), R, n);
        d["qp_iterations"] = to_array(std::move(qp), R, n);
        d["status"] = to_array(std::move(status), R, n);
        d["allocations"] = to_array(std::move(allocations), R, n);
        d["allocations_measured"] = count != nullptr;
        return d;
      },
      "controller"_a, "problems"_a, "repeats"_a = 1, "reset"_a = true,
      "Replay recorded problem dicts through controller.compute() (in order, warm-started; reset() before "
      "each repeat unless reset=False). Returns a dict of (repeats, n) arrays: time_us (steady_clock wall "
      "time per call; an NmpcController is called as prepare() + feedback(), split = True, and prepare_us / "
      "feedback_us hold the two phases, else zeros), sqp_iterations, qp_iterations, status, allocations (heap allocations per call, -1 "
      "when libdcmpc_alloc_counter.so is not preloaded), and allocations_measured.");
  m.def(
      "allocation_count",
      []() -> long {
        const CountFn count = alloc_counter();
        return count ? count() : -1;
      },
      "Heap allocations made by the calling thread so far (libdcmpc_alloc_counter.so preloaded), else -1.");
}
