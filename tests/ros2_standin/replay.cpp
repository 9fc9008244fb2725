// The controller manager's part, for the tests: load the controller plugin (dlopen + the
// stand-in PLUGINLIB_EXPORT_CLASS factory), init -> configure -> activate -> update x N ->
// deactivate, with the hardware played by tarek's compiled plant step (tarek_advance of
// tarek/codegen/c/advance.c). Counts every operator new / malloc made inside update().
//
// usage: replay CONTROLLER.so PLANT.so CASE_FILE OUT_FILE [STATUS_FILE] [OPTION...]
// OPTION: --parameter NAME=true|false|X[,X...] (a ROS parameter the controller manager would
//   take from the YAML: a bool, or a double array), --publish-every K (the realtime publisher's
//   thread runs after every K-th update only, so the updates between find it busy)
// CASE_FILE (text): n steps substeps rate; q0[n]; v0[n]; noise rows (steps x 2n: q then v);
//   n_segments; starts[n_segments]; npi; pis[n_segments*npi]; disturbances[n_segments*n];
//   n_plant_p; plant_p[n_plant_p]; nan_step (-1: none: a step whose position reads NaN)
// OUT_FILE (text): one row a step: return code, q[n], v[n], tau[n]; "deactivated" and the
//   efforts after on_deactivate; "allocations K C": in update, and in on_configure (C > 0 shows
//   that the counter sees both operator new and the C allocator)
// STATUS_FILE (text): every message the controller published on ~/status, one a line: the step
//   it was published after, then its data. The realtime publisher's thread is played between
//   two updates (realtime_tools::standin::publish_pending), outside the allocation count.
// Exit status: 0 done, 2 bad usage or files, 3 init failed, 4 configure refused, 5 interface
//   names, 6 activate refused, 7 plant step failed, 8 deactivate refused.
#include <dlfcn.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <new>
#include <string>
#include <vector>

#include "controller_interface/controller_interface.hpp"
#include "realtime_tools/realtime_publisher.hpp"
#include "std_msgs/msg/float64_multi_array.hpp"

static bool g_counting = false;
static long g_allocations = 0;

void * operator new(std::size_t size)
{
  if (g_counting) ++g_allocations;
  void * p = std::malloc(size ? size : 1);
  if (!p) throw std::bad_alloc();
  return p;
}
void operator delete(void * p) noexcept { std::free(p); }
void operator delete(void * p, std::size_t) noexcept { std::free(p); }

extern "C" {
// the C allocator too (the block is C): interposed in this executable, seen by the plugin
void * __libc_malloc(std::size_t);
void * __libc_calloc(std::size_t, std::size_t);
void * __libc_realloc(void *, std::size_t);
void * malloc(std::size_t size)
{
  if (g_counting) ++g_allocations;
  return __libc_malloc(size);
}
void * calloc(std::size_t n, std::size_t size)
{
  if (g_counting) ++g_allocations;
  return __libc_calloc(n, size);
}
void * realloc(void * p, std::size_t size)
{
  if (g_counting) ++g_allocations;
  return __libc_realloc(p, size);
}
}

struct Segments
{
  int n_segments;
  const long long * segment_start;
  const double * segment_pi;
  const double * segment_disturbance;
  const double * plant_p;
};
using advance_fn = int (*)(double *, double *, const double *, long long, int, const Segments *);

template <typename T>
static std::vector<T> read(std::ifstream & in, std::size_t count)
{
  std::vector<T> values(count);
  for (auto & x : values) in >> x;
  return values;
}

static rclcpp::Parameter parameter_value(const std::string & text)
{
  if (text == "true" || text == "false") return rclcpp::Parameter(text == "true");
  std::vector<double> values;
  std::size_t at = 0;
  while (at <= text.size()) {
    const std::size_t comma = std::min(text.find(',', at), text.size());
    values.push_back(std::stod(text.substr(at, comma - at)));
    at = comma + 1;
  }
  return rclcpp::Parameter(values);
}

int main(int argc, char ** argv)
{
  std::vector<std::string> files;
  std::map<std::string, rclcpp::Parameter> parameters;
  std::size_t publish_every = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--parameter" && i + 1 < argc) {
      const std::string assignment = argv[++i];
      const std::size_t equals = assignment.find('=');
      if (equals == std::string::npos) {
        std::fprintf(stderr, "--parameter needs NAME=VALUE, got %s\n", assignment.c_str());
        return 2;
      }
      parameters[assignment.substr(0, equals)] = parameter_value(assignment.substr(equals + 1));
    } else if (arg == "--publish-every" && i + 1 < argc) {
      publish_every = std::stoul(argv[++i]);
    } else {
      files.push_back(arg);
    }
  }
  if (files.size() != 4 && files.size() != 5) {
    std::fprintf(stderr,
      "usage: replay CONTROLLER.so PLANT.so CASE_FILE OUT_FILE [STATUS_FILE] [--parameter NAME=VALUE] "
      "[--publish-every K]\n");
    return 2;
  }
  void * controller_lib = dlopen(files[0].c_str(), RTLD_NOW);
  void * plant_lib = dlopen(files[1].c_str(), RTLD_NOW);
  if (!controller_lib || !plant_lib) {
    std::fprintf(stderr, "dlopen: %s\n", dlerror());
    return 2;
  }
  using create_fn = controller_interface::ControllerInterface * (*)();
  auto create = reinterpret_cast<create_fn>(dlsym(controller_lib, "pluginlib_standin_create"));
  auto advance = reinterpret_cast<advance_fn>(dlsym(plant_lib, "tarek_advance"));
  if (!create || !advance) {
    std::fprintf(stderr, "dlsym: %s\n", dlerror());
    return 2;
  }
  std::ifstream in(files[2]);
  std::size_t n, steps;
  int substeps;
  unsigned int rate;
  in >> n >> steps >> substeps >> rate;
  auto q = read<double>(in, n), v = read<double>(in, n);
  auto noise = read<double>(in, steps * 2 * n);
  std::size_t n_segments, npi, n_plant_p;
  in >> n_segments;
  auto starts = read<long long>(in, n_segments);
  in >> npi;
  auto pis = read<double>(in, n_segments * npi);
  auto disturbances = read<double>(in, n_segments * n);
  in >> n_plant_p;
  auto plant_p = read<double>(in, n_plant_p);
  long nan_step;
  in >> nan_step;
  if (!in) {
    std::fprintf(stderr, "bad case file\n");
    return 2;
  }
  Segments segments{static_cast<int>(n_segments), starts.data(), pis.data(), disturbances.data(),
    plant_p.data()};

  std::FILE * status_out = files.size() == 5 ? std::fopen(files[4].c_str(), "w") : nullptr;
  std::size_t step = 0;
  rclcpp::standin::sink<std_msgs::msg::Float64MultiArray>() =
    [&](const std_msgs::msg::Float64MultiArray & msg) {
      if (!status_out) return;
      std::fprintf(status_out, "%zu", step);
      for (double x : msg.data) std::fprintf(status_out, " %.17g", x);
      std::fprintf(status_out, "\n");
    };
  std::unique_ptr<controller_interface::ControllerInterface> controller(create());
  if (controller->init("tarek_controller", rate, parameters) != controller_interface::return_type::OK) {
    return 3;
  }
  const rclcpp_lifecycle::State unconfigured(1, "unconfigured"), inactive(2, "inactive"),
    active(3, "active");
  g_counting = true;  // the counter's own check: configure allocates (parameters, the block's work memory)
  const auto configured = controller->on_configure(unconfigured);
  g_counting = false;
  const long configure_allocations = g_allocations;
  g_allocations = 0;
  if (configured != controller_interface::CallbackReturn::SUCCESS) return 4;

  // the hardware's values: what the state interfaces read (measured) and the efforts
  std::vector<double> measured(2 * n), effort(n, 0.0);
  std::vector<hardware_interface::LoanedStateInterface> state_interfaces;
  std::vector<hardware_interface::LoanedCommandInterface> command_interfaces;
  const auto state_names = controller->state_interface_configuration().names;
  const auto command_names = controller->command_interface_configuration().names;
  if (state_names.size() != 2 * n || command_names.size() != n) return 5;
  for (std::size_t i = 0; i < 2 * n; ++i) {
    const auto slash = state_names[i].find('/');
    state_interfaces.emplace_back(std::make_shared<const hardware_interface::StateInterface>(
      state_names[i].substr(0, slash), state_names[i].substr(slash + 1), &measured[i]));
  }
  for (std::size_t j = 0; j < n; ++j) {
    const auto slash = command_names[j].find('/');
    command_interfaces.emplace_back(
      std::make_shared<hardware_interface::CommandInterface>(
        command_names[j].substr(0, slash), command_names[j].substr(slash + 1), &effort[j]),
      nullptr);
  }
  auto measure = [&](std::size_t k) {
    for (std::size_t j = 0; j < n; ++j) {
      measured[2 * j] = q[j] + noise[k * 2 * n + j];
      measured[2 * j + 1] = v[j] + noise[k * 2 * n + n + j];
      if (static_cast<long>(k) == nan_step) measured[2 * j] = std::nan("");
    }
  };
  controller->assign_interfaces(std::move(command_interfaces), std::move(state_interfaces));
  measure(0);
  if (controller->on_activate(inactive) != controller_interface::CallbackReturn::SUCCESS) return 6;

  std::FILE * out = std::fopen(files[3].c_str(), "w");
  const rclcpp::Duration period = rclcpp::Duration::from_seconds(1.0 / rate);
  for (std::size_t k = 0; k < steps; ++k) {
    step = k;
    measure(k);
    const rclcpp::Time time(static_cast<int64_t>(k) * period.nanoseconds());
    g_counting = true;
    const auto result = controller->update(time, period);
    g_counting = false;
    if ((k + 1) % publish_every == 0) realtime_tools::standin::publish_pending();
    std::fprintf(out, "%d", static_cast<int>(result));
    for (double x : q) std::fprintf(out, " %.17g", x);
    for (double x : v) std::fprintf(out, " %.17g", x);
    for (double x : effort) std::fprintf(out, " %.17g", x);
    std::fprintf(out, "\n");
    if (result != controller_interface::return_type::OK) break;  // the manager deactivates it
    if (advance(q.data(), v.data(), effort.data(), static_cast<long long>(k) * substeps, substeps,
          &segments)) return 7;
  }
  if (controller->on_deactivate(active) != controller_interface::CallbackReturn::SUCCESS) return 8;
  std::fprintf(out, "deactivated");
  for (double x : effort) std::fprintf(out, " %.17g", x);
  std::fprintf(out, "\nallocations %ld %ld\n", g_allocations, configure_allocations);
  std::fclose(out);
  controller->release_interfaces();
  controller.reset();
  if (status_out) std::fclose(status_out);
  return 0;
}
