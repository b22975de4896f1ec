#include "ros_io.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <sstream>

#include "copulacov/controller.hpp"
#include "copulacov/errors.hpp"
#include "copulacov/scenario_loader.hpp"

namespace copulacov::nodes {
namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

}  // namespace

std::string robot_topic(const std::string& pattern, const std::string& ros_name) {
  std::string topic = pattern;
  const std::string key = "{name}";
  for (size_t at = topic.find(key); at != std::string::npos; at = topic.find(key, at + ros_name.size())) {
    topic.replace(at, key.size(), ros_name);
  }
  return topic;
}

double yaw_from_quaternion(double x, double y, double z, double w) {
  if (!(std::isfinite(x) && std::isfinite(y) && std::isfinite(z) && std::isfinite(w))) {
    throw InputError("quaternion has a non-finite component");
  }
  const double norm = std::sqrt(x * x + y * y + z * z + w * w);
  if (std::abs(norm - 1.0) > 0.1) {
    std::ostringstream os;
    os << "quaternion (" << x << ", " << y << ", " << z << ", " << w << ") has norm " << norm
       << ", not a rotation (needs 1 +- 0.1)";
    throw InputError(os.str());
  }
  x /= norm;
  y /= norm;
  z /= norm;
  w /= norm;
  return wrap_to_two_pi(std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)));
}

std::vector<double> quaternion_from_yaw(double yaw_rad) {
  return {0.0, 0.0, std::sin(0.5 * yaw_rad), std::cos(0.5 * yaw_rad)};
}

std::vector<std::int8_t> occupancy_cells(const CoverageMap& map) {
  const int cells = map.grid().cells();
  std::vector<std::int8_t> out(static_cast<size_t>(cells));
  for (int cell = 0; cell < cells; ++cell) {
    const double share = map.value(cell) / map.c_star();
    out[static_cast<size_t>(cell)] =
        share >= 1.0 ? std::int8_t{100} : static_cast<std::int8_t>(std::clamp(std::floor(100.0 * share), 0.0, 99.0));
  }
  return out;
}

std::string Parameters::string(const std::string& key, const std::string& fallback) const {
  XmlRpc::XmlRpcValue value;
  if (!node_.getParam(key, value)) return fallback;
  if (value.getType() != XmlRpc::XmlRpcValue::TypeString) {
    throw InputError("parameter " + name(key) + " = " + value.toXml() + ": expected a string");
  }
  return static_cast<std::string>(value);
}

std::string Parameters::required_string(const std::string& key) const {
  if (!node_.hasParam(key)) throw InputError("parameter " + name(key) + " is missing (a string)");
  return string(key, "");
}

bool Parameters::boolean(const std::string& key, bool fallback) const {
  XmlRpc::XmlRpcValue value;
  if (!node_.getParam(key, value)) return fallback;
  if (value.getType() == XmlRpc::XmlRpcValue::TypeBoolean) return static_cast<bool>(value);
  if (value.getType() == XmlRpc::XmlRpcValue::TypeString) {
    const std::string s = static_cast<std::string>(value);
    if (s == "true" || s == "false") return s == "true";
  }
  throw InputError("parameter " + name(key) + " = " + value.toXml() + ": expected true or false");
}

double Parameters::positive(const std::string& key, double fallback) const {
  XmlRpc::XmlRpcValue value;
  if (!node_.getParam(key, value)) return fallback;
  double x = 0.0;
  if (value.getType() == XmlRpc::XmlRpcValue::TypeDouble) {
    x = static_cast<double>(value);
  } else if (value.getType() == XmlRpc::XmlRpcValue::TypeInt) {
    x = static_cast<int>(value);
  } else {
    throw InputError("parameter " + name(key) + " = " + value.toXml() + ": expected a number");
  }
  if (!(std::isfinite(x) && x > 0.0)) {
    throw InputError("parameter " + name(key) + " = " + std::to_string(x) + ": must be a finite number > 0");
  }
  return x;
}

std::vector<std::string> Parameters::strings(const std::string& key) const {
  XmlRpc::XmlRpcValue value;
  if (!node_.getParam(key, value)) return {};
  if (value.getType() == XmlRpc::XmlRpcValue::TypeString) {
    const std::string s = static_cast<std::string>(value);
    return s.empty() ? std::vector<std::string>{} : std::vector<std::string>{s};
  }
  const std::string expected = ": expected a list of strings";
  if (value.getType() != XmlRpc::XmlRpcValue::TypeArray) throw InputError("parameter " + name(key) + expected);
  std::vector<std::string> out;
  for (int i = 0; i < value.size(); ++i) {
    if (value[i].getType() != XmlRpc::XmlRpcValue::TypeString) throw InputError("parameter " + name(key) + expected);
    out.push_back(static_cast<std::string>(value[i]));
  }
  return out;
}

Scenario load_scenario_parameter(const Parameters& parameters) {
  return load_scenario_file(parameters.required_string("scenario"), parameters.strings("set"));
}

bool ros_node_stopping() { return g_stop; }

int run_ros_node(const std::string& executable, const std::string& node_name, int argc, char** argv,
                 const std::function<int(ros::NodeHandle&, const Parameters&, const Scenario&)>& body) {
  ros::init(argc, argv, node_name, ros::init_options::NoSigintHandler);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  try {
    ros::NodeHandle node;
    const Parameters parameters(ros::NodeHandle("~"));
    const Scenario scenario = load_scenario_parameter(parameters);
    const int code = body(node, parameters, scenario);
    ros::shutdown();
    return code;
  } catch (const InputError& e) {
    std::fprintf(stderr, "%s: error: %s\n", executable.c_str(), e.what());
    return 2;
  }
}

}  // namespace copulacov::nodes
