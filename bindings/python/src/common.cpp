// Shared helpers of the Python bindings (common.hpp).
#include "common.hpp"

#include <cstdint>
#include <string>

namespace underfoot::python {

py::object ToPython(const nlohmann::json& j) {
  switch (j.type()) {
    case nlohmann::json::value_t::null:
      return py::none();
    case nlohmann::json::value_t::boolean:
      return py::bool_(j.get<bool>());
    case nlohmann::json::value_t::number_integer:
      return py::int_(j.get<std::int64_t>());
    case nlohmann::json::value_t::number_unsigned:
      return py::int_(j.get<std::uint64_t>());
    case nlohmann::json::value_t::number_float:
      return py::float_(j.get<double>());
    case nlohmann::json::value_t::string:
      return py::str(j.get_ref<const std::string&>());
    case nlohmann::json::value_t::array: {
      py::list l;
      for (const auto& v : j) l.append(ToPython(v));
      return l;
    }
    case nlohmann::json::value_t::object: {
      py::dict d;
      for (const auto& [k, v] : j.items()) d[py::str(k)] = ToPython(v);
      return d;
    }
    default:
      return py::none();
  }
}

py::object JsonLoads(const std::string& text) { return py::module_::import("json").attr("loads")(text); }
py::object FromJson(const nlohmann::json& j) { return JsonLoads(j.dump()); }
py::object FromJson(const nlohmann::ordered_json& j) { return JsonLoads(j.dump()); }

}  // namespace underfoot::python
