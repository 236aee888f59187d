#include "wtsim/campaign/campaign.hpp"

// Parsing and expanding a campaign file into runs; the expectations they are held against.

#include <cstdio>
#include <set>

#include "wtsim/config/yaml_reader.hpp"

namespace wtsim::campaign {
using config::ConfigError;
using config::MapReader;

namespace {

std::string mark_of(const std::string& file, const YAML::Node& n) {
  const YAML::Mark m = n.Mark();
  return file + ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1);
}

std::string sanitize(const std::string& s) {
  std::string o;
  for (char ch : s) {
    const bool ok = std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '-' ||
                    ch == '_' || ch == '=';
    o += ok ? ch : '_';
  }
  return o;
}

std::string fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char ch : s) {
    h ^= ch;
    h *= 1099511628211ULL;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::string show_value(const YAML::Node& v) {
  if (v.IsScalar()) return v.Scalar();
  YAML::Emitter e;
  e << YAML::Flow << v;
  return e.c_str();
}

struct Setting {
  std::string key;
  YAML::Node value;
  std::string origin;
};

struct GroupSpec {
  std::string name;
  std::string description;
  Expectation expect;
  std::vector<Setting> set;
  std::vector<std::pair<std::string, std::vector<Setting>>> matrix;  // key -> choices
};

GroupSpec read_group(const MapReader& g, const std::string& file, bool matrix_allowed) {
  GroupSpec spec;
  spec.name = g.string("name");
  if (spec.name.empty() || sanitize(spec.name) != spec.name) {
    g.fail("name", "a non-empty name of letters, digits, '.', '-' or '_'");
  }
  if (g.has("set")) {
    const YAML::Node set = g.raw("set");
    if (!set.IsMap()) g.fail("set", "a mapping of key paths to values");
    for (const auto& kv : set) {
      spec.set.push_back({kv.first.Scalar(), kv.second, mark_of(file, kv.second)});
    }
  } else {
    g.raw("set");
  }
  spec.description = g.string("description", "");
  if (auto e = g.optional_map("expect")) {
    Expectation& x = spec.expect;
    x.present = true;
    std::vector<std::string> outcomes;
    for (const sim::Outcome o : sim::kAllOutcomes) outcomes.emplace_back(sim::to_string(o));
    x.outcome = *sim::parse_outcome(e->choice("outcome", outcomes, "completed"));
    if (e->has("prediction_error_radps")) {
      x.prediction_error_radps = e->number("prediction_error_radps", config::positive());
    }
    std::vector<std::string> causes;
    for (const control::FaultCause c : control::kAllFaultCauses) {
      causes.emplace_back(control::to_string(c));
    }
    if (e->has("fault")) x.fault = *control::parse_fault_cause(e->choice("fault", causes));
    if (e->has("fault_at_s")) {
      const YAML::Node w = e->raw("fault_at_s");
      const std::string what = "a window [earliest_s, latest_s] with earliest <= latest";
      try {
        if (!w.IsSequence() || w.size() != 2) throw YAML::Exception(YAML::Mark(), "");
        x.fault_min_s = w[0].as<double>();
        x.fault_max_s = w[1].as<double>();
      } catch (const YAML::Exception&) {
        e->fail("fault_at_s", what);
      }
      if (!(x.fault_min_s <= x.fault_max_s)) e->fail("fault_at_s", what);
    }
    if (x.outcome != sim::Outcome::kTripped && (e->has("fault") || e->has("fault_at_s"))) {
      e->fail("outcome", "tripped when fault or fault_at_s is given");
    }
    e->finish();
  }
  if (matrix_allowed && g.has("matrix")) {
    const YAML::Node m = g.raw("matrix");
    if (!m.IsMap() || m.size() == 0) g.fail("matrix", "a mapping of key paths to lists");
    for (const auto& kv : m) {
      const std::string key = kv.first.Scalar();
      if (!kv.second.IsSequence() || kv.second.size() == 0) {
        g.fail_node(kv.second, g.key_path("matrix") + "." + key, "a non-empty list of values");
      }
      std::vector<Setting> choices;
      for (std::size_t i = 0; i < kv.second.size(); ++i) {
        const YAML::Node v = kv.second[i];
        choices.push_back({key, v, mark_of(file, v)});
      }
      spec.matrix.emplace_back(key, std::move(choices));
    }
  } else if (matrix_allowed) {
    g.raw("matrix");
  }
  g.finish();
  return spec;
}

}  // namespace

bool meets(const Expectation& e, const sim::Metrics& m, std::string* why) {
  if (!e.present) return true;
  std::string w;
  if (m.outcome != e.outcome) {
    w = "expected " + std::string(sim::to_string(e.outcome)) + ", got " +
        std::string(sim::to_string(m.outcome));
  } else if (e.fault != control::FaultCause::kNone && m.fault != e.fault) {
    w = "expected fault " + std::string(control::to_string(e.fault)) + ", got " +
        std::string(control::to_string(m.fault));
  } else if (e.outcome == sim::Outcome::kTripped) {
    const double at = m.fault_at_s;
    if (at < e.fault_min_s || at > e.fault_max_s) {
      w = "fault at " + std::to_string(at) + " s, outside the expected window";
    }
  }
  if (why) *why = w;
  return w.empty();
}

bool meets_prediction(const Expectation& e, const RunRecord& r, std::string* why) {
  std::string w;
  if (e.prediction_error_radps && r.realtime) {
    const RealtimeRecord& t = *r.realtime;
    if (!t.prediction_rms_radps) {
      w = "no prediction error (" + t.prediction_missing + ")";
    } else if (!(*t.prediction_rms_radps <= *e.prediction_error_radps)) {
      w = "prediction error " + std::to_string(*t.prediction_rms_radps) +
          " rad/s RMS, above the expected " + std::to_string(*e.prediction_error_radps);
    }
  }
  if (why) *why = w;
  return w.empty();
}

std::pair<int, int> parse_shard(const std::string& s) {
  const auto slash = s.find('/');
  int i = 0, n = 0;
  try {
    if (slash == std::string::npos) throw std::invalid_argument("");
    std::size_t p1 = 0, p2 = 0;
    i = std::stoi(s.substr(0, slash), &p1);
    n = std::stoi(s.substr(slash + 1), &p2);
    if (p1 != slash || p2 != s.size() - slash - 1) throw std::invalid_argument("");
  } catch (const std::exception&) {
    throw std::invalid_argument("--shard '" + s + "': expected i/N with 1 <= i <= N");
  }
  if (n < 1 || i < 1 || i > n) {
    throw std::invalid_argument("--shard '" + s + "': expected i/N with 1 <= i <= N");
  }
  return {i, n};
}

std::vector<std::size_t> shard(std::size_t runs, int i, int n) {
  std::vector<std::size_t> out;
  for (std::size_t k = 0; k < runs; ++k) {
    if (static_cast<int>(k % static_cast<std::size_t>(n)) == i - 1) out.push_back(k);
  }
  return out;
}

Campaign load_campaign(const std::string& path, const std::vector<std::string>& sets) {
  const YAML::Node root = config::load_yaml_file(path);
  const MapReader doc = MapReader::document(root, path);
  Campaign c;
  c.file = path;
  c.name = doc.string("name");
  doc.string("description", "");
  c.base = doc.path_value("base");
  std::vector<GroupSpec> groups;
  // groups: and runs: are lists of the same mappings; a run has no matrix.
  for (const auto& [key, matrix_allowed] : {std::pair{"groups", true}, std::pair{"runs", false}}) {
    const YAML::Node list = doc.raw(key);
    if (!list.IsDefined() || list.IsNull()) continue;
    if (!list.IsSequence()) doc.fail(key, std::string("a list of ") + key);
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string kp = std::string(key) + "[" + std::to_string(i) + "]";
      if (!list[i].IsMap()) doc.fail_node(list[i], kp, "a mapping");
      groups.push_back(
          read_group(MapReader(list[i], kp,
                               std::make_shared<MapReader::Context>(MapReader::Context{path, {}})),
                     path, matrix_allowed));
    }
  }
  doc.finish();
  if (groups.empty()) doc.fail("groups", "at least one group or run");

  YAML::Node base_root = config::load_yaml_file(c.base);
  const config::Overrides base_overridden = config::apply_overrides(base_root, sets);
  std::set<std::string> ids, group_names;
  for (const GroupSpec& g : groups) {
    if (!group_names.insert(g.name).second) {
      throw ConfigError(path + ": two groups or runs are named '" + g.name + "'");
    }
    // Cartesian product, the last key varying fastest.
    std::size_t total = 1;
    for (const auto& m : g.matrix) total *= m.second.size();
    for (std::size_t n = 0; n < total; ++n) {
      std::vector<std::size_t> idx(g.matrix.size());
      for (std::size_t k = g.matrix.size(), rest = n; k-- > 0;) {
        idx[k] = rest % g.matrix[k].second.size();
        rest /= g.matrix[k].second.size();
      }
      YAML::Node d = YAML::Clone(base_root);
      config::Overrides ov = base_overridden;
      Run run;
      for (const std::string& s : sets) {  // as given: key=value
        const auto eq = s.find('=');
        run.overrides.emplace_back(s.substr(0, eq), s.substr(eq + 1));
      }
      run.group = g.name;
      run.description = g.description;
      run.expect = g.expect;
      for (const Setting& s : g.set) {
        config::apply_override(d, s.key, s.value, s.origin, ov);
        run.overrides.emplace_back(s.key, show_value(s.value));
      }
      std::string id = g.name;
      for (std::size_t k = 0; k < g.matrix.size(); ++k) {
        const Setting& s = g.matrix[k].second[idx[k]];
        config::apply_override(d, s.key, s.value, s.origin, ov);
        run.params.emplace_back(s.key, show_value(s.value));
        run.overrides.emplace_back(s.key, show_value(s.value));
        const auto dot = s.key.rfind('.');
        id += "__" + (dot == std::string::npos ? s.key : s.key.substr(dot + 1)) + "=" +
              (s.value.IsScalar() ? s.value.Scalar() : "_" + std::to_string(idx[k]));
      }
      run.id = sanitize(id);
      if (!ids.insert(run.id).second) {
        throw ConfigError(path + ": two runs would share the directory name '" + run.id + "'");
      }
      run.scenario = config::read_scenario(d, c.base, ov);
      YAML::Emitter e;
      e << d;
      run.fingerprint = fnv1a(e.c_str());
      c.runs.push_back(std::move(run));
    }
  }
  return c;
}

}  // namespace wtsim::campaign
