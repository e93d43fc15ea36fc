#include "cnnslam/system/system_config.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <utility>
#include <variant>
#include <vector>

#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"

namespace cnnslam::system {
namespace fs = std::filesystem;

namespace {
using Field = std::variant<std::string*, int*, double*, float*, bool*>;

// Every setting by its dotted key, in the dump's order. One list, so that the dump, the reader and the
// run.json echo cannot disagree.
std::vector<std::pair<std::string, Field>> fields(SystemConfig& c) {
  KeyframeGraphSettings& g = c.graph_tuning;
  OdometrySettings& o = c.odometry;
  tracking::TrackerSettings& t = c.odometry.tracker;
  return {
      {"depth_source", &c.depth_source},
      {"model", &c.model},
      {"semantic_model", &c.semantic_model},
      {"network_threads", &c.network_threads},
      {"sequential", &c.sequential},
      {"processing.width", &c.width},
      {"processing.height", &c.height},
      {"processing.levels", &c.levels},
      {"depth.refine", &c.refine},
      {"depth.propagation", &c.propagation},
      {"depth.consistency_uncertainty", &c.consistency_uncertainty},
      {"graph.enabled", &c.graph},
      {"graph.loops", &c.loops},
      {"graph.bundle", &c.bundle},
      {"graph.geometric_edges", &c.geometric_edges},
      {"graph.depth_correction", &c.depth_correction},
      {"graph.depth_correction_image_check", &c.depth_correction_image_check},
      // The key-frame graph's own settings (keyframe_graph.h).
      {"graph.view_candidates", &g.view_candidates},
      {"graph.view_max_distance", &g.view_max_distance},
      {"graph.view_max_angle_deg", &g.view_max_angle_deg},
      {"graph.loop_min_separation", &g.loop_min_separation},
      {"graph.tracking_sigma_translation", &g.tracking_sigma_translation},
      {"graph.tracking_sigma_rotation", &g.tracking_sigma_rotation},
      {"graph.tracking_sigma_log_scale", &g.tracking_sigma_log_scale},
      {"graph.view_sigma_translation", &g.view_sigma_translation},
      {"graph.view_sigma_rotation", &g.view_sigma_rotation},
      {"graph.view_sigma_log_scale", &g.view_sigma_log_scale},
      {"graph.loop_sigma_translation", &g.loop_sigma_translation},
      {"graph.loop_sigma_rotation", &g.loop_sigma_rotation},
      {"graph.loop_sigma_log_scale", &g.loop_sigma_log_scale},
      {"graph.reinit_sigma", &g.reinit_sigma},
      {"graph.view_max_reciprocal_translation", &g.view_max_reciprocal_translation},
      {"graph.view_max_reciprocal_rotation_deg", &g.view_max_reciprocal_rotation_deg},
      {"graph.max_log_scale_inconsistency", &g.max_log_scale_inconsistency},
      {"graph.loop_max_rotation_from_graph_deg", &g.loop_max_rotation_from_graph_deg},
      {"graph.align_min_usable_share", &g.align_min_usable_share},
      {"graph.align_max_residual_rms", &g.align_max_residual_rms},
      {"graph.align_finest_level", &g.align_finest_level},
      {"graph.measured_information", &g.measured_information},
      {"graph.measured_depth_error", &g.measured_depth_error},
      {"graph.feature_rotations", &g.feature_rotations},
      {"graph.feature_rotation_neighbours", &g.feature_rotation_neighbours},
      {"graph.feature_min_inliers", &g.feature_min_inliers},
      {"graph.feature_max_deviation_deg", &g.feature_max_deviation_deg},
      {"graph.feature_sigma_rotation", &g.feature_sigma_rotation},
      {"graph.rotation_edge_sigma_loose", &g.rotation_edge_sigma_loose},
      {"graph.bundle_window", &g.bundle_window},
      {"graph.bundle_max_rotation_from_pair_deg", &g.bundle_max_rotation_from_pair_deg},
      {"graph.bundle_fixed", &g.bundle_fixed},
      {"graph.bundle_loops", &g.bundle_loops},
      {"graph.bundle_min_inliers", &g.bundle_min_inliers},
      {"graph.bundle_min_scale_samples", &g.bundle_min_scale_samples},
      {"graph.bundle_share_information", &g.bundle_share_information},
      {"graph.bundle_sigma_translation", &g.bundle_sigma_translation},
      {"graph.bundle_sigma_rotation", &g.bundle_sigma_rotation},
      {"graph.bundle_sigma_focal_px", &g.bundle_sigma_focal_px},
      {"graph.bundle_sigma_log_scale", &g.bundle_sigma_log_scale},
      {"graph.bundle_sigma_px", &g.bundle.sigma_px},
      {"graph.bundle_sigma_log_depth", &g.bundle.sigma_log_depth},
      {"graph.bundle_refine_matches", &g.bundle_refine_matches},
      {"graph.bundle_refine_window_px", &g.bundle_refinement.window_px},
      {"graph.bundle_refine_max_back_px", &g.bundle_refinement.max_back_px},
      {"graph.bundle_refine_max_shift_px", &g.bundle_refinement.max_shift_px},
      {"graph.geometric_window", &g.geometric_window},
      {"graph.geometric_voxel", &g.geometric_voxel},
      {"graph.geometric_max_distance", &g.geometric_max_distance},
      {"graph.geometric_min_fitness", &g.geometric_min_fitness},
      {"graph.queue_capacity", &g.queue_capacity},
      {"keyframes.max_relative_translation", &c.keyframes.max_relative_translation},
      {"keyframes.max_rotation_deg", &c.keyframes.max_rotation_deg},
      {"keyframes.min_overlap", &c.keyframes.min_overlap},
      {"keyframes.max_residual_growth", &c.keyframes.max_residual_growth},
      {"keyframes.reuse_within", &c.keyframes.reuse_within},
      {"keyframes.max_pending_frames", &o.max_pending_frames},
      {"keyframes.max_pending_spacing", &o.max_pending_spacing},
      // Direct tracking (tracking/direct_tracker.h) and its points (tracking/reference_frame.h).
      {"tracker.huber_k", &t.huber_k},
      {"tracker.image_noise_sigma", &t.image_noise_sigma},
      {"tracker.estimate_brightness", &t.estimate_brightness},
      {"tracker.brightness_sigma_a", &t.brightness_sigma_a},
      {"tracker.brightness_sigma_b", &t.brightness_sigma_b},
      {"tracker.convergence_eps", &t.convergence_eps},
      {"tracker.lambda_initial", &t.lambda_initial},
      {"tracker.min_usable_share", &t.min_usable_share},
      {"tracker.max_residual_rms", &t.max_residual_rms},
      {"tracker.max_residual_ratio", &t.max_residual_ratio},
      {"tracker.min_hessian_condition", &t.min_hessian_condition},
      {"tracker.depth_error_grid", &t.depth_error_grid},
      {"tracker.depth_residual", &t.depth_residual},
      {"tracker.occlusion_frames", &t.occlusion_frames},
      {"selection.min_gradient", &o.selection.min_gradient},
      {"selection.max_points_level0", &o.selection.max_points_level0},
      {"selection.min_points", &o.selection.min_points},
      {"selection.max_depth_jump", &o.selection.max_depth_jump},
      // What the odometry does when tracking fails (system/odometry.h).
      {"recovery.recent_keyframes", &o.recovery_keyframes},
      {"recovery.max_translation_per_frame", &o.max_translation_per_frame},
      {"recovery.max_rotation_deg_per_frame", &o.max_rotation_deg_per_frame},
      {"recovery.motion_hypotheses", &o.recovery.motion_hypotheses},
      {"recovery.hypothesis_rotation_deg", &o.recovery.hypothesis_rotation_deg},
      {"recovery.hypotheses_tracked", &o.recovery.hypotheses_tracked},
      {"recovery.duplicate_max_difference", &o.recovery.duplicate_max_difference},
      {"recovery.relocalisation", &o.recovery.relocalisation},
      {"recovery.relocalise_max_translation", &o.recovery.relocalise_max_translation},
      {"recovery.relocalise_max_rotation_deg", &o.recovery.relocalise_max_rotation_deg},
      {"recovery.reinit_after_s", &o.recovery.reinit_after_s},
      {"recovery.reinit_after_frames", &o.recovery.reinit_after_frames},
      {"refinement.stride", &o.refinement.stride},
      {"refinement.rebuild_every", &o.refinement.rebuild_every},
      // The simulated network of --depth-source simulated (cnn/simulated_depth.h).
      {"simulated_network.blur_sigma_px", &c.simulated_network.blur_sigma_px},
      {"simulated_network.bias_amplitude", &c.simulated_network.bias_amplitude},
      {"simulated_network.noise_relative", &c.simulated_network.noise_relative},
      {"simulated_network.scene_bias_amplitude", &c.simulated_network.scene_bias_amplitude},
      {"simulated_network.scene_bias_wavelength_m", &c.simulated_network.scene_bias_wavelength_m},
      {"simulated_network.relative", &c.simulated_network.relative},
      // Monocular key-frame depth (system/cnn_depth_source.h).
      {"cnn_depth.first_relative_sigma", &c.cnn_depth.first_relative_sigma},
      {"cnn_depth.min_relative_sigma", &c.cnn_depth.min_relative_sigma},
      {"cnn_depth.sigma_p2", &c.cnn_depth.sigma_p2},
      {"cnn_depth.image_check", &c.cnn_depth.image_check},
      // The global model (map/global_model.h, map/surfel_fusion.h) and its mesh (map/model_mesh.h).
      {"global_model.fusion", &c.global_model.fusion},
      {"global_model.stride", &c.global_model.stride},
      {"global_model.max_relative_sigma", &c.global_model.max_relative_sigma},
      {"global_model.voxel_pixels", &c.global_model.voxel_pixels},
      {"global_model.isolated_min_neighbours", &c.global_model.isolated_min_neighbours},
      {"global_model.surfel_association_sigmas", &c.global_model.surfels.association_sigmas},
      {"global_model.surfel_max_normal_angle_deg", &c.global_model.surfels.max_normal_angle_deg},
      {"global_model.surfel_free_space", &c.global_model.surfels.free_space},
      {"global_model.surfel_min_neighbours", &c.global_model.surfels.min_neighbours},
      {"global_model.surfel_neighbour_radii", &c.global_model.surfels.neighbour_radii},
      {"global_model.surfel_min_observations", &c.global_model.surfels.min_observations},
      {"global_model.surfel_registration_gate", &c.global_model.surfels.registration_gate},
      {"global_model.surfel_registration_min_samples", &c.global_model.surfels.registration_min_samples},
      {"global_model.mesh", &c.mesh},
      {"global_model.mesh_voxel_spacings", &c.mesh_settings.voxel_spacings},
      {"global_model.mesh_truncation_voxels", &c.mesh_settings.truncation_voxels},
      {"global_model.live", &c.live_model.enabled},
      {"global_model.live_cpu_share", &c.live_model.max_cpu_share},
  };
}

enum class Kind { Text, Integer, Number, Boolean };
Kind kindOf(const Field& f) {
  return std::visit(
      [](auto* p) {
        using T = std::remove_pointer_t<decltype(p)>;
        if constexpr (std::is_same_v<T, std::string>) return Kind::Text;
        else if constexpr (std::is_same_v<T, int>) return Kind::Integer;
        else if constexpr (std::is_same_v<T, double> || std::is_same_v<T, float>) return Kind::Number;
        else return Kind::Boolean;
      },
      f);
}

std::string typeName(const Field& f) {
  switch (kindOf(f)) {
    case Kind::Text: return "a string";
    case Kind::Integer: return "an integer";
    case Kind::Number: return "a number";
    case Kind::Boolean: break;
  }
  return "true or false";
}

// Flattens a YAML map into dotted keys; a key that is neither a group nor a setting is reported by the caller.
void flatten(const YAML::Node& node, const std::string& prefix, std::vector<std::pair<std::string, YAML::Node>>& out) {
  for (const auto& kv : node) {
    const std::string key = prefix + kv.first.as<std::string>();
    if (kv.second.IsMap()) flatten(kv.second, key + ".", out);
    else out.emplace_back(key, kv.second);
  }
}

void setFromYaml(const std::string& key, const Field& field, const YAML::Node& v, const std::string& source) {
  const auto bad = [&] {
    return Error(source + ": key '" + key + "' must be " + typeName(field) + ", got '" +
                 (v.IsScalar() ? v.Scalar() : std::string("a list")) + "'");
  };
  if (!v.IsScalar()) throw bad();
  try {
    std::visit(
        [&](auto* p) {
          using T = std::remove_pointer_t<decltype(p)>;
          const T value = v.as<T>();
          if constexpr (std::is_same_v<T, double> || std::is_same_v<T, float>)
            if (!std::isfinite(value)) throw bad();
          *p = value;
        },
        field);
  } catch (const YAML::Exception&) {
    throw bad();
  }
}

void setFromJson(const std::string& key, const Field& field, const nlohmann::json& v, const std::string& source) {
  const bool ok = std::visit(
      [&](auto* p) {
        using T = std::remove_pointer_t<decltype(p)>;
        if constexpr (std::is_same_v<T, std::string>) {
          if (!v.is_string()) return false;
        } else if constexpr (std::is_same_v<T, bool>) {
          if (!v.is_boolean()) return false;
        } else if constexpr (std::is_same_v<T, int>) {
          if (!v.is_number_integer()) return false;
        } else {
          if (!v.is_number() || !std::isfinite(v.get<double>())) return false;
        }
        *p = v.get<T>();
        return true;
      },
      field);
  if (!ok) throw Error(source + ": key '" + key + "' must be " + typeName(field) + ", got " + v.dump());
}

void flattenJson(const nlohmann::json& j, const std::string& prefix,
                 std::vector<std::pair<std::string, nlohmann::json>>& out) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string key = prefix + it.key();
    if (it->is_object()) flattenJson(*it, key + ".", out);
    else out.emplace_back(key, *it);
  }
}

Field* find(std::vector<std::pair<std::string, Field>>& all, const std::string& key) {
  for (auto& [k, f] : all)
    if (k == key) return &f;
  return nullptr;
}

std::string knownKeys(std::vector<std::pair<std::string, Field>>& all) {
  std::string s;
  for (const auto& [k, f] : all) s += (s.empty() ? "" : ", ") + k;
  return s;
}
// Sets each (dotted key, value) on a copy of `config`, which replaces it only when every key was known and
// well typed: a bad key leaves the configuration as it was.
template <typename Value, typename Set>
void applyEntries(const std::vector<std::pair<std::string, Value>>& entries, SystemConfig& config,
                  const std::string& source, Set set) {
  SystemConfig updated = config;
  auto all = fields(updated);
  for (const auto& [key, value] : entries) {
    Field* f = find(all, key);
    if (!f) throw Error(source + ": unknown key '" + key + "' (known: " + knownKeys(all) + ")");
    set(key, *f, value, source);
  }
  config = updated;
}
// A value as the dump writes it: strings quoted, numbers in their shortest form that reads back exactly, a
// float key's whole number with ".0" (so that the file says its type).
std::string valueText(const Field& field) {
  return std::visit(
      [](auto* p) -> std::string {
        using T = std::remove_pointer_t<decltype(p)>;
        if constexpr (std::is_same_v<T, std::string>) {
          YAML::Emitter e;
          e << YAML::DoubleQuoted << *p;
          return e.c_str();
        } else if constexpr (std::is_same_v<T, bool>) {
          return *p ? "true" : "false";
        } else {
          char buf[64];
          const auto r = std::to_chars(buf, buf + sizeof buf, *p);
          std::string v(buf, r.ptr);
          // A whole number stays a float for a float key (10.0, not 10), so the file says its type.
          if constexpr (std::is_same_v<T, double> || std::is_same_v<T, float>)
            if (v.find_first_of(".eEn") == std::string::npos) v += ".0";
          return v;
        }
      },
      field);
}
}  // namespace

std::string configToYaml(const SystemConfig& config) {
  SystemConfig c = config;
  // Written by hand rather than through a YAML tree: in fields()'s order, each group once (its keys are
  // listed together), numbers in their shortest form that reads back exactly.
  std::string out = "# cnnslam configuration (cnnslam config --dump); read with cnnslam run --config FILE.yaml\n";
  std::string group;
  for (const auto& [key, field] : fields(c)) {
    const std::size_t dot = key.find('.');
    const std::string g = dot == std::string::npos ? "" : key.substr(0, dot);
    const std::string name = dot == std::string::npos ? key : key.substr(dot + 1);
    if (g != group && !g.empty()) out += g + ":\n";
    group = g;
    const std::string value = valueText(field);
    out += (g.empty() ? "" : "  ") + name + ": " + value + "\n";
  }
  return out;
}

nlohmann::json configToJson(const SystemConfig& config) {
  SystemConfig c = config;
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [key, field] : fields(c)) {
    std::string path(1, '/');
    path += key;
    std::replace(path.begin(), path.end(), '.', '/');
    const nlohmann::json::json_pointer ptr(path);
    std::visit(
        [&](auto* p) {
          using T = std::remove_pointer_t<decltype(p)>;
          if constexpr (std::is_same_v<T, float>) {
            // The float's shortest decimal (0.4, not 0.4000000059604645), which reads back to the same float.
            char buf[32];
            const auto r = std::to_chars(buf, buf + sizeof buf, *p);
            j[ptr] = std::stod(std::string(buf, r.ptr));
          } else {
            j[ptr] = *p;
          }
        },
        field);
  }
  return j;
}

void applyConfigYaml(const std::string& yaml_text, SystemConfig& config, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw Error(source + ": not valid YAML (" + e.msg + ", line " + std::to_string(e.mark.line + 1) + ")");
  }
  if (root.IsNull()) return;  // an empty file: the defaults
  if (!root.IsMap()) throw Error(source + ": a configuration is a map of keys to values");
  std::vector<std::pair<std::string, YAML::Node>> entries;
  flatten(root, "", entries);
  applyEntries(entries, config, source, setFromYaml);
}

void applyConfigJson(const nlohmann::json& j, SystemConfig& config, const std::string& source) {
  if (j.is_null()) return;
  if (!j.is_object()) throw Error(source + ": a configuration is a map of keys to values");
  std::vector<std::pair<std::string, nlohmann::json>> entries;
  flattenJson(j, "", entries);
  applyEntries(entries, config, source, setFromJson);
}

void setConfigValue(SystemConfig& config, const std::string& key, const std::string& value, const std::string& source) {
  applyEntries(std::vector<std::pair<std::string, YAML::Node>>{{key, YAML::Node(value)}}, config, source, setFromYaml);
}

void setConfigAssignment(SystemConfig& config, const std::string& assignment, const std::string& source) {
  const std::size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw Error(source + ": '" + assignment + "' is not KEY=VALUE (e.g. keyframes.min_overlap=0.6)");
  setConfigValue(config, assignment.substr(0, eq), assignment.substr(eq + 1), source);
}

std::string configValueText(const SystemConfig& config, const std::string& key) {
  SystemConfig c = config;
  auto all = fields(c);
  const Field* f = find(all, key);
  if (!f) throw Error("unknown configuration key '" + key + "'");
  return valueText(*f);
}

std::string configValueType(const std::string& key) {
  SystemConfig c;
  auto all = fields(c);
  const Field* f = find(all, key);
  if (!f) throw Error("unknown configuration key '" + key + "'");
  switch (kindOf(*f)) {
    case Kind::Text: return "TEXT";
    case Kind::Integer: return "INT";
    case Kind::Number: return "FLOAT";
    case Kind::Boolean: break;
  }
  return "BOOL";
}

void loadConfigYaml(const fs::path& path, SystemConfig& config) {
  applyConfigYaml(util::readTextFile(path, "configuration file"), config, path.string());
}

}  // namespace cnnslam::system
