#include "underfoot/pipelines/recipe.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <span>
#include <sstream>

#include "underfoot/io/crc32.hpp"
#include "underfoot/io/input_file.hpp"
#include "underfoot/io/names.hpp"
#include "underfoot/io/shown_text.hpp"
#include "underfoot/pipelines/toml_reader.hpp"

namespace underfoot::pipelines {
namespace {

using Reader = detail::TomlReader;

/// A table's entries in file order (toml++ iterates keys sorted by name).
std::vector<std::pair<const toml::key*, const toml::node*>> InFileOrder(const toml::table& t) {
  std::vector<std::pair<const toml::key*, const toml::node*>> out;
  for (const auto& [k, v] : t) out.emplace_back(&k, &v);
  std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) {
    const auto& sa = a.first->source().begin;
    const auto& sb = b.first->source().begin;
    return sa.line != sb.line ? sa.line < sb.line : sa.column < sb.column;
  });
  return out;
}

bool ValidName(std::string_view s) {
  if (s.empty() || (std::isalpha(static_cast<unsigned char>(s[0])) == 0 && s[0] != '_')) return false;
  return std::all_of(s.begin(), s.end(),
                     [](char c) { return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_'; });
}

/// A duration as a whole number of clock samples.
std::size_t Samples(const Reader& r, const toml::table& t, std::string_view key, const std::string& path,
                    double seconds, double rate, std::size_t minimum, std::size_t maximum) {
  const double exact = seconds * rate;
  const double rounded = std::round(exact);
  const toml::node* n = t.get(key);
  const int line = n != nullptr ? static_cast<int>(n->source().begin.line) : static_cast<int>(t.source().begin.line);
  if (rounded > static_cast<double>(maximum)) {
    r.Fail(line, Reader::Join(path, std::string(key)),
           fmt::format("{} s is {:.0f} clock samples at {} Hz; at most {} are allowed (docs/recipes.md, Bounds)",
                       seconds, rounded, rate, maximum));
  }
  if (std::fabs(exact - rounded) > 1e-6 * std::max(1.0, exact)) {
    r.Fail(line, Reader::Join(path, std::string(key)),
           fmt::format("{} s is not a whole number of clock samples at {} Hz ({} samples)", seconds, rate, exact));
  }
  if (rounded < static_cast<double>(minimum)) {
    r.Fail(line, Reader::Join(path, std::string(key)),
           fmt::format("{} s is {} clock samples at {} Hz; at least {} are needed", seconds, rounded, rate, minimum));
  }
  return static_cast<std::size_t>(rounded);
}

/// The [model] table of `root`: its type, then the keys that model declares (DescribeModel).
models::train::ModelSpec ParseModel(const Reader& r, const toml::table& root) {
  const toml::table& t = r.Table(root, "model", "");
  const std::string type = r.Choice(t, "type", "model", models::train::kClassifierKinds);
  models::train::ModelSpec spec = *models::train::DefaultModelSpec(type);
  detail::TomlConfigReader reader(root, r.file(), "");
  reader.Table("model", "the classifier");
  models::train::DescribeModel(spec, reader);
  reader.CheckDeclaredTables({"type"});
  if (const auto* m = std::get_if<models::train::MlpParams>(&spec)) {
    if (const toml::node* hidden = t.get("hidden"))
      r.Bound(static_cast<int>(hidden->source().begin.line), "model.hidden", m->hidden.size(), kMaxMlpLayers,
              "hidden layers");
  }
  return spec;
}

/// [segments] and [windows] into rec.segments, window_s/_samples and hop_s/_samples (docs/recipes.md).
void ParseSegments(const Reader& r, const toml::table& root, Recipe& rec) {
  const toml::node* sn = root.get("segments");
  if (sn != nullptr && !sn->is_table()) r.Fail(*sn, "segments", "must be a table");
  const toml::table empty;
  const toml::table& st = sn != nullptr ? *sn->as_table() : empty;
  const std::string type = r.Choice(st, "type", "segments", {"windows", "strides", "contacts"}, "windows");
  auto& seg = rec.segments;
  seg.line = sn != nullptr ? static_cast<int>(sn->source().begin.line) : 0;
  const double rate = rec.clock_rate_hz;
  if (type == "windows") {
    r.CheckKeys(st, "segments", {"type"});
    const auto& wt = r.Table(root, "windows", "");
    r.CheckKeys(wt, "windows", {"length_s", "hop_s"});
    rec.window_s = r.Number(wt, "length_s", "windows", std::nullopt, 0.0, 1e6, true);
    rec.hop_s = r.Number(wt, "hop_s", "windows", std::nullopt, 0.0, 1e6, true);
    rec.window_samples = Samples(r, wt, "length_s", "windows", rec.window_s, rate, 2, kMaxWindowSamples);
    rec.hop_samples = Samples(r, wt, "hop_s", "windows", rec.hop_s, rate, 1, kMaxHopSamples);
    seg.config.type = core::SegmentType::kWindows;
    seg.config.windows = {static_cast<std::uint32_t>(rec.window_samples), static_cast<std::uint32_t>(rec.hop_samples)};
    return;
  }
  if (const toml::node* w = root.get("windows")) {
    r.Fail(*w, "windows",
           fmt::format("is for fixed windows; segments.type = \"{}\" takes its longest segment from "
                       "segments.max_s",
                       type));
  }
  const bool strides = type == "strides";
  if (strides) {
    r.CheckKeys(st, "segments", {"type", "channel", "on", "off", "min_s", "max_s", "warmup", "steady_tolerance"});
  } else {
    r.CheckKeys(st, "segments", {"type", "channel", "on", "off", "min_s", "max_s", "margin_s"});
  }
  const std::string channel = r.String(st, "channel", "segments");
  const auto key = rec.FindChannel(channel);
  if (!key) r.Fail(*st.get("channel"), "segments.channel", fmt::format("\"{}\" is not a channel", channel));
  if ((rec.channel_streams[*key] & ~rec.RequiredStreams()) != 0) {
    r.Fail(*st.get("channel"), "segments.channel",
           fmt::format("\"{}\" needs an optional stream; the segments must be cut on required streams", channel));
  }
  seg.key = *key;
  const double on = r.Number(st, "on", "segments", std::nullopt, -1e300, 1e300);
  const double off = r.Number(st, "off", "segments", std::nullopt, -1e300, 1e300);
  if (!(off < on)) r.Fail(*st.get("off"), "segments.off", fmt::format("{} must be below segments.on ({})", off, on));
  const double min_s = r.Number(st, "min_s", "segments", std::nullopt, 0.0, 1e6, true);
  const double max_s = r.Number(st, "max_s", "segments", std::nullopt, 0.0, 1e6, true);
  const std::size_t min_n = Samples(r, st, "min_s", "segments", min_s, rate, strides ? 2 : 1, kMaxWindowSamples);
  const std::size_t max_n = Samples(r, st, "max_s", "segments", max_s, rate, 2, kMaxWindowSamples);
  if (max_n < min_n) {
    r.Fail(*st.get("max_s"), "segments.max_s",
           fmt::format("{} s must not be below segments.min_s ({} s)", max_s, min_s));
  }
  rec.hop_s = 0.0;
  rec.hop_samples = 0;
  if (strides) {
    seg.config.type = core::SegmentType::kStrides;
    auto& c = seg.config.strides;
    c.mode = core::SegmentationMode::kContactOnset;
    c.on_threshold = on;
    c.off_threshold = off;
    if (!(off > -2147483648.0 && on < 2147483647.0)) {
      r.Fail(*st.get("on"), "segments.on", "strides take thresholds within the 32-bit range (ADC counts)");
    }
    c.min_stride_samples = static_cast<std::uint32_t>(min_n);
    c.max_stride_samples = static_cast<std::uint32_t>(max_n);
    c.warmup_strides = static_cast<std::uint32_t>(r.Integer(st, "warmup", "segments", 2, 0, 1000000));
    c.steady_tolerance = r.Number(st, "steady_tolerance", "segments", 0.15, 0.0, 1.0, true);
    rec.window_samples = max_n;
  } else {
    seg.config.type = core::SegmentType::kContacts;
    auto& c = seg.config.contacts;
    c.on_threshold = on;
    c.off_threshold = off;
    c.min_contact_samples = static_cast<std::uint32_t>(min_n);
    c.max_contact_samples = static_cast<std::uint32_t>(max_n);
    const double margin_s = r.Number(st, "margin_s", "segments", 0.0, 0.0, 1e6);
    const std::size_t margin = Samples(r, st, "margin_s", "segments", margin_s, rate, 0, kMaxWindowSamples);
    c.margin_samples = static_cast<std::uint32_t>(margin);
    if (min_n + 2 * margin < 2) {
      r.Fail(*st.get("min_s"), "segments.min_s",
             "a contact of min_s with its margins must hold at least 2 clock samples (raise min_s or margin_s)");
    }
    rec.window_samples = max_n + 2 * margin;
    if (rec.window_samples > kMaxWindowSamples) {
      r.Fail(*st.get("max_s"), "segments.max_s",
             fmt::format("max_s + 2 margin_s is {} clock samples; at most {} are allowed (docs/recipes.md, Bounds)",
                         rec.window_samples, kMaxWindowSamples));
    }
  }
  rec.window_s = static_cast<double>(rec.window_samples) / rate;
  if (const auto made = core::Segmenter::Make(seg.config); !made) {
    r.Fail(seg.line, "segments", made.error().message);
  }
}
}  // namespace

std::optional<std::size_t> Recipe::FindChannel(std::string_view channel) const {
  const auto it = std::find(channel_names.begin(), channel_names.end(), channel);
  if (it == channel_names.end()) return std::nullopt;
  return static_cast<std::size_t>(it - channel_names.begin());
}

std::string SegmentsName(const Recipe& recipe) {
  switch (recipe.segments.config.type) {
    case core::SegmentType::kStrides:
      return "strides";
    case core::SegmentType::kContacts:
      return "contacts";
    default:
      return "windows";
  }
}

std::uint32_t Recipe::RequiredStreams() const {
  std::uint32_t bits = 0;
  for (std::size_t s = 0; s < streams.size(); ++s) {
    if (streams[s].required) bits |= 1U << s;
  }
  return bits;
}

namespace {

constexpr std::string_view kSealPrefix = "# underfoot-checksum: crc32=";

}  // namespace

bool CheckRecipeSeal(const std::string& text, const std::string& name) {
  if (text.rfind("# underfoot-checksum", 0) != 0) return false;
  const auto nl = text.find('\n');
  const std::string_view line(text.data(), nl == std::string::npos ? text.size() : nl);
  const auto bad = [&] {
    return RecipeError(fmt::format("{}:1: damaged seal line, expected '{}<8 lowercase hex> bytes=<n>', found '{}'",
                                   name, kSealPrefix, io::ShownText(line)));
  };
  if (nl == std::string::npos || line.rfind(kSealPrefix, 0) != 0) throw bad();
  const std::string_view rest = line.substr(kSealPrefix.size());
  std::size_t bytes = 0;
  std::uint32_t crc = 0;
  if (rest.size() < 8 + 7 || !io::ParseCrcText(rest.substr(0, 8), crc) || rest.substr(8, 7) != " bytes=" ||
      !io::ParseDecimalText(rest.substr(15), bytes)) {
    throw bad();
  }
  const std::string_view body(text.data() + nl + 1, text.size() - nl - 1);
  if (body.size() != bytes) {
    throw RecipeError(fmt::format(
        "{}: the seal covers {} bytes, {} follow it: the recipe was {} since it was sealed; after a "
        "deliberate edit, seal it again with `underfoot seal {}`",
        name, bytes, body.size(), body.size() < bytes ? "truncated or edited" : "extended or edited", name));
  }
  const std::uint32_t actual = io::Crc32(body);
  if (actual != crc) {
    throw RecipeError(fmt::format(
        "{}: checksum mismatch (seal {:08x}, content {:08x}): the recipe was damaged or edited since it was "
        "sealed; after a deliberate edit, seal it again with `underfoot seal {}`",
        name, crc, actual, name));
  }
  return true;
}

using detail::ParseToml;

std::string SealRecipe(const std::string& text) {
  std::string body = text;
  if (body.rfind("# underfoot-checksum", 0) == 0) {
    const auto nl = body.find('\n');
    body = nl == std::string::npos ? std::string() : body.substr(nl + 1);
  }
  toml::table root;
  try {
    root = toml::parse(body);
  } catch (const toml::parse_error& e) {
    throw RecipeError(fmt::format("line {}: TOML syntax: {}", e.source().begin.line, e.description()));
  }
  if (!root.contains("sealed"))
    body = "sealed = true  # refuse this file if the seal line above is damaged or removed\n" + body;
  return fmt::format("{}{:08x} bytes={}\n", kSealPrefix, io::Crc32(body), body.size()) + body;
}

Recipe ParseRecipe(const std::string& text, const std::string& name) {
  const bool sealed = CheckRecipeSeal(text, name);
  const Reader r(name);
  const toml::table root = ParseToml(text, name);
  Recipe rec;
  rec.source = name;
  if (const auto* method = root.get("method")) {
    r.Fail(*method, "method",
           "a method recipe (docs/recipes.md, \"Method recipes\"): `underfoot evaluate --recipe` and `train --recipe` "
           "run it; this command takes a dataset recipe");
  }
  r.CheckKeys(root, "",
              {"recipe_version", "sealed", "name", "dataset", "streams", "clock", "derived", "segments", "windows",
               "features", "model", "smoothing", "unknown", "evaluation"});
  if (const auto* key = root.get("sealed")) {
    if (!key->is_boolean()) r.Fail(*key, "sealed", "expected true or false");
    if (key->as_boolean()->get() && !sealed) {
      r.Fail(*key, "sealed",
             "the recipe says it is sealed, but its first line is not a seal line (removed or damaged); seal it again "
             "with `underfoot seal` after checking its content");
    }
  }
  const auto version = r.Integer(root, "recipe_version", "", std::nullopt, 1, INT32_MAX);
  if (version > kRecipeVersion) {
    r.Fail(*root.get("recipe_version"), "recipe_version",
           fmt::format("version {} is newer than this build understands ({})", version, kRecipeVersion));
  }
  rec.name = r.String(root, "name", "");
  if (rec.name.empty() || !std::all_of(rec.name.begin(), rec.name.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '-';
      })) {
    r.Fail(*root.get("name"), "name", "must be letters, digits, _ or - (it names the output files)");
  }

  // [dataset]
  const auto& ds = r.Table(root, "dataset", "");
  r.CheckKeys(ds, "dataset", {"label", "label_column", "classes"});
  const std::string label = r.Choice(ds, "label", "dataset", {"folder", "file_name", "column"});
  rec.label = label == "file_name" ? LabelSource::kFileName
              : label == "column"  ? LabelSource::kColumn
                                   : LabelSource::kFolder;
  if (rec.label == LabelSource::kColumn) {
    rec.label_column = r.String(ds, "label_column", "dataset");
  } else if (const toml::node* lc = ds.get("label_column")) {
    r.Fail(*lc, "dataset.label_column", "only with label = \"column\"");
  }
  rec.classes = r.Strings(ds, "classes", "dataset");
  if (rec.classes.size() < 2) r.Fail(*ds.get("classes"), "dataset.classes", "at least 2 classes are needed");
  if (rec.classes.size() > kMaxRecipeClasses) {
    r.Fail(*ds.get("classes"), "dataset.classes", fmt::format("at most {} classes", kMaxRecipeClasses));
  }
  // A class name becomes a folder name ({class}/...) or part of a file name: the one name rule.
  for (std::size_t i = 0; i < rec.classes.size(); ++i) {
    r.Name((*ds.get("classes")->as_array())[i], fmt::format("dataset.classes[{}]", i), rec.classes[i], "class name");
  }

  // [streams.*]
  const auto& st = r.Table(root, "streams", "");
  for (const auto& [key_ptr, node_ptr] : InFileOrder(st)) {
    const toml::key& key = *key_ptr;
    const toml::node& node = *node_ptr;
    const std::string path = "streams." + std::string(key.str());
    if (!node.is_table()) r.Fail(node, path, "must be a table");
    const auto& t = *node.as_table();
    r.CheckKeys(t, path,
                {"file", "time_column", "time_unit", "channels", "rate_hz", "required", "trailing_delimiter",
                 "delimiter", "columns", "missing", "bag", "topic", "stamp", "fields"});
    StreamSpec s;
    s.name = std::string(key.str());
    s.line = static_cast<int>(key.source().begin.line);
    r.Name(s.line, path, s.name, "stream name");
    // A CSV file per run ("file"), or a topic of a ROS bag per run ("bag", docs/ros.md).
    const bool bag = t.get("bag") != nullptr;
    const char* file_key = bag ? "bag" : "file";
    if (bag) {
      for (const char* csv_only : {"file", "time_column", "time_unit", "trailing_delimiter", "delimiter", "columns"}) {
        if (t.get(csv_only) != nullptr)
          r.Fail(*t.get(csv_only), path + "." + csv_only,
                 "is a key of a CSV stream; a bag stream (bag = ...) reads its times from the messages (stamp)");
      }
    } else {
      for (const char* bag_only : {"topic", "stamp", "fields"}) {
        if (t.get(bag_only) != nullptr)
          r.Fail(*t.get(bag_only), path + "." + bag_only, "is a key of a bag stream: it needs bag = \"{run}.bag\"");
      }
    }
    s.file_pattern = r.String(t, file_key, path);
    {
      // A file name, or "<folder>/<file>" (one folder per run): {run} once, in one part; no empty,
      // "." or ".." part (CheckInside also keeps every path inside --data).
      const auto slash = s.file_pattern.find('/');
      const auto count = [](const std::string& in, const std::string& what) {
        std::size_t n = 0;
        for (auto at = in.find(what); at != std::string::npos; at = in.find(what, at + 1)) ++n;
        return n;
      };
      const bool one_slash = slash == std::string::npos || s.file_pattern.find('/', slash + 1) == std::string::npos;
      const std::string folder = slash == std::string::npos ? std::string() : s.file_pattern.substr(0, slash);
      const std::string file = slash == std::string::npos ? s.file_pattern : s.file_pattern.substr(slash + 1);
      const auto bad_part = [](const std::string& part) { return part.empty() || part == "." || part == ".."; };
      if (count(s.file_pattern, "{run}") != 1 || !one_slash || bad_part(file) ||
          (slash != std::string::npos && bad_part(folder)) || s.file_pattern.find('\\') != std::string::npos) {
        r.Fail(*t.get(file_key), path + "." + file_key,
               "must be a file name containing {run} once (\"pro_{run}.csv\"), or a folder and a file name with {run} "
               "in one of them "
               "(\"{run}/wheels.csv\", one folder per run)");
      }
    }
    const bool has_class = s.file_pattern.find("{class}") != std::string::npos;
    if (has_class != (rec.label == LabelSource::kFileName)) {
      r.Fail(*t.get(file_key), path + "." + file_key,
             has_class ? "contains {class}, which needs dataset.label = \"file_name\""
                       : "needs {class} where the class name stands (dataset.label = \"file_name\")");
    }
    // A bag stream's live lines (`underfoot stream`) are "time,<channels>", as a CSV stream's.
    s.time_column = bag ? std::string("time") : r.String(t, "time_column", path);
    s.time_unit = r.Choice(t, "time_unit", path, {"s", "ms", "us", "ns"}, "s");
    s.time_scale = s.time_unit == "ms" ? 1e-3 : s.time_unit == "us" ? 1e-6 : s.time_unit == "ns" ? 1e-9 : 1.0;
    s.trailing_delimiter = r.Bool(t, "trailing_delimiter", path, false);
    {
      const std::string d = r.Choice(t, "delimiter", path, {",", ";", "\t", "|", "whitespace"}, ",");
      s.delimiter = d == "whitespace" ? ' ' : d.front();
      if (s.trailing_delimiter && s.delimiter == ' ')
        r.Fail(*t.get("trailing_delimiter"), path + ".trailing_delimiter",
               "has no meaning with delimiter = \"whitespace\" (blanks at the end of a row are ignored)");
    }
    s.skip_missing_rows = r.Choice(t, "missing", path, {"refuse", "skip_row"}, "refuse") == "skip_row";
    if (t.get("columns") != nullptr) {
      s.columns = r.Strings(t, "columns", path);
      for (std::size_t i = 0; i < s.columns.size(); ++i) {
        const toml::node& at = (*t.get("columns")->as_array())[i];
        r.Name(at, fmt::format("{}.columns[{}]", path, i), s.columns[i], "column name");
        for (std::size_t j = 0; j < i; ++j) {
          if (s.columns[j] == s.columns[i])
            r.Fail(at, fmt::format("{}.columns[{}]", path, i),
                   fmt::format("\"{}\" is already columns[{}]", s.columns[i], j));
        }
      }
      if (s.columns.empty()) r.Fail(*t.get("columns"), path + ".columns", "must name at least the time column");
    }
    s.channels = r.Strings(t, "channels", path);
    for (std::size_t i = 0; i < s.channels.size(); ++i) {
      const toml::node& at = (*t.get("channels")->as_array())[i];
      const std::string key_i = fmt::format("{}.channels[{}]", path, i);
      r.Name(at, key_i, s.channels[i], "channel name");
      if (!ValidName(s.channels[i])) {
        r.Fail(at, key_i, fmt::format("\"{}\" is not usable as a channel name (letters, digits, _)", s.channels[i]));
      }
    }
    r.Bound(s.line, path + ".channels", s.channels.size(), kMaxRecipeChannels, "channels");
    if (bag) {
      s.topic = r.String(t, "topic", path);
      if (s.topic.empty() || s.topic.find_first_of(" \t\r\n") != std::string::npos)
        r.Fail(*t.get("topic"), path + ".topic", "must be a topic name (\"/imu/data\")");
      s.stamp_from_header = r.Choice(t, "stamp", path, {"header", "receive"}, "header") == "header";
      const auto& fields = r.Table(t, "fields", path);
      for (const auto& [field_key, field_node] : fields) {
        if (std::find(s.channels.begin(), s.channels.end(), std::string(field_key.str())) == s.channels.end())
          r.Fail(field_node, path + ".fields." + std::string(field_key.str()),
                 fmt::format("is not a channel of the stream (channels: {})", fmt::join(s.channels, ", ")));
      }
      for (const auto& c : s.channels) {
        const toml::node* f = fields.get(c);
        if (f == nullptr)
          r.Fail(
              static_cast<int>(fields.source().begin.line), path + ".fields." + c,
              "missing: every channel needs the message field it is read from (\"angular_velocity.x\", docs/ros.md)");
        s.fields.push_back(r.String(fields, c, path + ".fields"));
        if (s.fields.back().empty()) r.Fail(*f, path + ".fields." + c, "must name a message field");
      }
    }
    if (!s.columns.empty()) {
      // The columns stand for the header the files lack: every column read must be one of them.
      std::vector<std::string> read{s.time_column};
      read.insert(read.end(), s.channels.begin(), s.channels.end());
      for (const auto& column : read) {
        if (std::find(s.columns.begin(), s.columns.end(), column) == s.columns.end())
          r.Fail(*t.get("columns"), path + ".columns",
                 fmt::format("does not name \"{}\" ({} of the stream), so it could not be read", column,
                             column == s.time_column ? "the time column" : "a channel"));
      }
    }
    const toml::node* rate = t.get("rate_hz");
    s.rate_line = rate != nullptr ? static_cast<int>(rate->source().begin.line) : s.line;
    if (rate != nullptr && rate->is_string()) {
      r.Choice(t, "rate_hz", path, {"measure"});
    } else if (rate != nullptr) {
      s.rate_hz = r.NumberNode(*rate, path + ".rate_hz", 0.0, 1e7, true);
    }
    s.required = r.Bool(t, "required", path, true);
    rec.streams.push_back(std::move(s));
  }
  if (rec.streams.empty()) r.Fail(st, "streams", "at least one stream is needed");
  if (rec.streams.size() > kMaxRecipeStreams)
    r.Fail(st, "streams", fmt::format("at most {} streams", kMaxRecipeStreams));
  if (std::none_of(rec.streams.begin(), rec.streams.end(), [](const StreamSpec& s) { return s.required; })) {
    r.Fail(st, "streams", "at least one stream must be required (it defines the runs)");
  }
  for (std::size_t s = 0; s < rec.streams.size(); ++s) {
    for (const auto& c : rec.streams[s].channels) {
      if (rec.FindChannel(c)) {
        r.Fail(rec.streams[s].line, "streams." + rec.streams[s].name + ".channels",
               fmt::format("channel \"{}\" is already a channel of another stream", c));
      }
      rec.channel_names.push_back(c);
      rec.channel_streams.push_back(1U << s);
    }
  }
  rec.num_stream_channels = rec.channel_names.size();
  r.Bound(static_cast<int>(st.source().begin.line), "streams", rec.num_stream_channels, kMaxRecipeChannels,
          "channels over all streams");

  // [clock]
  const auto& ck = r.Table(root, "clock", "");
  r.CheckKeys(ck, "clock", {"rate_hz", "method"});
  rec.clock_rate_hz = r.Number(ck, "rate_hz", "clock", std::nullopt, 0.0, 1e7, true);
  rec.clock_rate_line = ck.get("rate_hz") != nullptr ? static_cast<int>(ck.get("rate_hz")->source().begin.line) : 0;
  rec.clock_method = r.Choice(ck, "method", "clock", {"linear", "hold"}, "linear") == "hold" ? ClockMethod::kHold
                                                                                             : ClockMethod::kLinear;

  // [derived]
  if (const toml::node* dn = root.get("derived")) {
    if (!dn->is_table()) r.Fail(*dn, "derived", "must be a table");
    for (const auto& [key_ptr, node_ptr] : InFileOrder(*dn->as_table())) {
      const toml::node& node = *node_ptr;
      const std::string k(key_ptr->str());
      const std::string path = "derived." + k;
      if (!node.is_string()) r.Fail(node, path, "must be an expression string");
      r.Name(node, path, k, "derived channel name");
      if (!ValidName(k)) r.Fail(node, path, "is not usable as a channel name (letters, digits, _)");
      if (rec.channel_names.size() >= kMaxRecipeChannels) {
        r.Fail(node, path,
               fmt::format("more than {} channels (streams' and derived together; docs/recipes.md, Bounds)",
                           kMaxRecipeChannels));
      }
      if (rec.FindChannel(k)) r.Fail(node, path, "a channel of that name already exists");
      DerivedSpec d;
      d.name = k;
      d.text = *node.value<std::string>();
      d.line = static_cast<int>(node.source().begin.line);
      try {
        d.expression = Expression::Compile(d.text, [&](std::string_view n) { return rec.FindChannel(n); });
      } catch (const ExpressionError& e) {
        r.Fail(node, path, fmt::format("column {} of \"{}\": {}", e.column(), d.text, e.what()));
      }
      std::uint32_t needs = 0;
      for (const std::size_t c : d.expression.inputs()) needs |= rec.channel_streams[c];
      rec.channel_names.push_back(k);
      rec.channel_streams.push_back(needs);
      rec.derived.push_back(std::move(d));
    }
  }

  // [segments], [windows]
  ParseSegments(r, root, rec);
  const toml::table& wt = rec.segments.windows() ? r.Table(root, "windows", "") : *root.get("segments")->as_table();
  const std::string length_key = rec.segments.windows() ? "windows.length_s" : "segments.max_s";
  const toml::node& length_node = *wt.get(rec.segments.windows() ? "length_s" : "max_s");
  if (rec.window_samples * rec.channel_names.size() > kMaxWindowValues) {
    r.Fail(length_node, length_key,
           fmt::format(
               "{} clock samples x {} channels = {} window values, at most {} are allowed (docs/recipes.md, Bounds)",
               rec.window_samples, rec.channel_names.size(), rec.window_samples * rec.channel_names.size(),
               kMaxWindowValues));
  }
  for (const auto& s : rec.streams) {
    if (s.rate_hz && *s.rate_hz * rec.window_s < 2.0) {
      r.Fail(length_node, length_key,
             fmt::format("{} s holds fewer than 2 samples of stream {} ({} Hz)", rec.window_s, s.name, *s.rate_hz));
    }
  }

  // [[features]]
  const toml::node* fn = root.get("features");
  if (fn == nullptr)
    r.Fail(static_cast<int>(root.source().begin.line), "features", "missing (an array of [[features]] tables)");
  if (!fn->is_array_of_tables()) r.Fail(*fn, "features", "must be an array of tables ([[features]])");
  const auto& fa = *fn->as_array();
  r.Bound(static_cast<int>(fn->source().begin.line), "features", fa.size(), kMaxFeatureBlocks, "[[features]] blocks");
  std::size_t num_features = 0;
  for (std::size_t i = 0; i < fa.size(); ++i) {
    const std::string path = fmt::format("features[{}]", i);
    const auto& t = *fa[i].as_table();
    FeatureBlock b;
    b.line = static_cast<int>(t.source().begin.line);
    const auto channels_of = [&](const std::vector<std::string>& names, const toml::node& where,
                                 const std::string& key) {
      std::vector<std::size_t> out;
      for (const auto& n : names) {
        const auto c = rec.FindChannel(n);
        if (!c)
          r.Fail(where, key,
                 fmt::format("unknown channel \"{}\" (channels: {})", n, fmt::join(rec.channel_names, ", ")));
        out.push_back(*c);
      }
      return out;
    };
    if (t.contains("correlations")) {
      r.CheckKeys(t, path, {"correlations"});
      b.kind = FeatureBlock::Kind::kCorrelations;
      const auto& pa = r.Array(t, "correlations", path);
      for (std::size_t j = 0; j < pa.size(); ++j) {
        const std::string key = fmt::format("{}.correlations[{}]", path, j);
        const toml::array* pair = pa[j].as_array();
        if (pair == nullptr || pair->size() != 2 || !(*pair)[0].is_string() || !(*pair)[1].is_string()) {
          r.Fail(pa[j], key, "must be a pair of channel names [\"a\", \"b\"]");
        }
        const auto cs = channels_of({*(*pair)[0].value<std::string>(), *(*pair)[1].value<std::string>()}, pa[j], key);
        if (cs[0] == cs[1]) r.Fail(pa[j], key, "a channel's correlation with itself is always 1");
        b.pairs.emplace_back(cs[0], cs[1]);
      }
    } else if (t.contains("curves")) {
      r.CheckKeys(t, path, {"channels", "curves", "window_s", "points"});
      b.kind = FeatureBlock::Kind::kCurves;
      b.channels = channels_of(r.Strings(t, "channels", path), *t.get("channels"), path + ".channels");
      const auto names = r.Strings(t, "curves", path);
      const auto& ca = *t.get("curves")->as_array();
      for (std::size_t j = 0; j < names.size(); ++j) {
        const auto d = features::DescriptorFromName(names[j]);
        if (!d) {
          r.Fail(ca[j], fmt::format("{}.curves[{}]", path, j),
                 fmt::format("unknown curve descriptor \"{}\" (known: rms, mav, var, wl, var_centred)", names[j]));
        }
        b.curves.push_back(*d);
      }
      const double window_s = r.Number(t, "window_s", path, std::nullopt, 0.0, 1e6, true);
      b.curve_window = Samples(r, t, "window_s", path, window_s, rec.clock_rate_hz, 2, rec.window_samples);
      b.curve_points = static_cast<std::size_t>(r.Integer(t, "points", path, std::nullopt, 2, 1024));
    } else if (t.contains("bands_hz")) {
      r.CheckKeys(t, path, {"channels", "bands_hz", "nfft", "log", "window"});
      b.kind = FeatureBlock::Kind::kBands;
      b.channels = channels_of(r.Strings(t, "channels", path), *t.get("channels"), path + ".channels");
      const auto& ba = r.Array(t, "bands_hz", path);
      const double nyquist = rec.clock_rate_hz / 2;
      for (std::size_t j = 0; j < ba.size(); ++j) {
        const std::string key = fmt::format("{}.bands_hz[{}]", path, j);
        const toml::array* pair = ba[j].as_array();
        if (pair == nullptr || pair->size() != 2) r.Fail(ba[j], key, "must be a pair [lo_hz, hi_hz]");
        const double lo = r.NumberNode((*pair)[0], key, 0.0, nyquist);
        const double hi = r.NumberNode((*pair)[1], key, 0.0, nyquist);
        if (!(hi > lo)) r.Fail(ba[j], key, fmt::format("hi {} must be above lo {}", hi, lo));
        b.bands_hz.emplace_back(lo, hi);
      }
      const auto nfft = r.Integer(t, "nfft", path, std::nullopt, 2, static_cast<std::int64_t>(kMaxRecipeNfft));
      b.nfft = static_cast<std::size_t>(nfft);
      if ((b.nfft & (b.nfft - 1)) != 0 || b.nfft < rec.window_samples) {
        r.Fail(*t.get("nfft"), path + ".nfft",
               fmt::format("{} must be a power of two >= the window length ({} samples)", nfft, rec.window_samples));
      }
      b.log = r.Bool(t, "log", path, false);
      b.hann = r.Choice(t, "window", path, {"none", "hann"}, "none") == "hann";
    } else {
      r.CheckKeys(t, path, {"channels", "stats"});
      b.kind = FeatureBlock::Kind::kStats;
      b.channels = channels_of(r.Strings(t, "channels", path), *t.get("channels"), path + ".channels");
      const auto names = r.Strings(t, "stats", path);
      const auto& sa = *t.get("stats")->as_array();
      for (std::size_t j = 0; j < names.size(); ++j) {
        const auto s = features::ParseWindowStat(names[j]);
        if (!s) {
          std::vector<std::string> known;
          for (std::size_t k = 0; k < features::kNumWindowStats; ++k) {
            known.emplace_back(features::WindowStatName(static_cast<features::WindowStat>(k)));
          }
          r.Fail(sa[j], fmt::format("{}.stats[{}]", path, j),
                 fmt::format("unknown descriptor \"{}\" (known: {})", names[j], fmt::join(known, ", ")));
        }
        b.stats.push_back(*s);
      }
    }
    const std::size_t block_features = b.kind == FeatureBlock::Kind::kCorrelations ? b.pairs.size()
                                       : b.kind == FeatureBlock::Kind::kBands ? b.channels.size() * b.bands_hz.size()
                                       : b.kind == FeatureBlock::Kind::kCurves
                                           ? b.channels.size() * b.curves.size() * b.curve_points
                                           : b.channels.size() * b.stats.size();
    num_features += block_features;
    r.Bound(b.line, path, num_features, kMaxRecipeFeatures, "features in this and the blocks above");
    rec.features.push_back(std::move(b));
  }

  // [model]
  rec.model = ParseModel(r, root);

  // [smoothing]
  if (const toml::node* sn = root.get("smoothing")) {
    if (!sn->is_table()) r.Fail(*sn, "smoothing", "must be a table");
    const auto& t = *sn->as_table();
    r.CheckKeys(t, "smoothing", {"type", "alpha", "switch_probability"});
    const std::string type = r.Choice(t, "type", "smoothing", {"none", "ema", "hmm"});
    rec.smoothing.type = type == "ema"   ? SmoothingSpec::Type::kEma
                         : type == "hmm" ? SmoothingSpec::Type::kHmm
                                         : SmoothingSpec::Type::kNone;
    rec.smoothing.alpha = r.Number(t, "alpha", "smoothing", rec.smoothing.alpha, 0.0, 1.0, true);
    rec.smoothing.switch_probability =
        r.Number(t, "switch_probability", "smoothing", rec.smoothing.switch_probability, 0.0, 1.0);
  }

  // [unknown]
  if (const toml::node* un = root.get("unknown")) {
    if (!un->is_table()) r.Fail(*un, "unknown", "must be a table");
    const auto& t = *un->as_table();
    r.CheckKeys(t, "unknown", {"enabled", "alpha", "smoothing_windows", "reference_windows", "neighbours"});
    auto& u = rec.unknown;
    u.given = true;
    u.line = static_cast<int>(un->source().begin.line);
    if (const auto* en = t.get("enabled")) {
      if (!en->is_boolean()) r.Fail(*en, "unknown.enabled", "expected true or false");
      u.enabled = en->as_boolean()->get();
    }
    u.params.alpha = r.Number(t, "alpha", "unknown", u.params.alpha, 0.0, 0.5, true);
    u.params.smoothing_windows = static_cast<std::size_t>(r.Integer(t, "smoothing_windows", "unknown", 10, 1, 1000));
    u.params.reference_windows = static_cast<std::size_t>(r.Integer(t, "reference_windows", "unknown", 512, 1, 4096));
    u.params.neighbours = static_cast<std::size_t>(r.Integer(t, "neighbours", "unknown", 5, 1, 100));
  }

  // [evaluation]
  const auto& ev = r.Table(root, "evaluation", "");
  r.CheckKeys(ev, "evaluation",
              {"folds", "partition_s", "repetitions", "seed", "missing_streams", "protocols", "reference", "mixed"});
  auto& e = rec.evaluation;
  e.reference = r.String(ev, "reference", "evaluation", std::string());
  e.folds = static_cast<std::size_t>(r.Integer(ev, "folds", "evaluation", 5, 2, 100));
  e.partition_s = r.Number(ev, "partition_s", "evaluation", 5.0, 0.0, 1e7, true);
  rec.partition_samples =
      Samples(r, ev, "partition_s", "evaluation", e.partition_s, rec.clock_rate_hz, rec.window_samples, kMaxHopSamples);
  e.repetitions = static_cast<std::size_t>(r.Integer(ev, "repetitions", "evaluation", 1, 1, 1000));
  e.seed = static_cast<std::uint64_t>(r.Integer(ev, "seed", "evaluation", 1, 0, INT64_MAX));
  e.missing = r.Choice(ev, "missing_streams", "evaluation", {"fallback", "skip"}, "fallback") == "skip"
                  ? MissingStreams::kSkip
                  : MissingStreams::kFallback;
  if (ev.contains("protocols")) {
    const auto ps = r.Strings(ev, "protocols", "evaluation");
    e.protocol_a = e.protocol_b = false;
    for (std::size_t i = 0; i < ps.size(); ++i) {
      if (ps[i] == "a") {
        e.protocol_a = true;
      } else if (ps[i] == "b") {
        e.protocol_b = true;
      } else {
        r.Fail((*ev.get("protocols")->as_array())[i], fmt::format("evaluation.protocols[{}]", i),
               fmt::format("\"{}\" is not a protocol (a: partitions, stratified; b: grouped by run)", ps[i]));
      }
    }
  }
  if (const toml::node* mn = ev.get("mixed")) {
    if (!mn->is_table()) r.Fail(*mn, "evaluation.mixed", "must be a table");
    const auto& t = *mn->as_table();
    r.CheckKeys(t, "evaluation.mixed", {"folder", "run", "label_column"});
    e.mixed.enabled = true;
    e.mixed.folder = r.String(t, "folder", "evaluation.mixed");
    e.mixed.run = r.String(t, "run", "evaluation.mixed");
    // Both become parts of a path under --data: the one name rule.
    r.Name(*t.get("folder"), "evaluation.mixed.folder", e.mixed.folder, "folder name");
    r.Name(*t.get("run"), "evaluation.mixed.run", e.mixed.run, "run name");
    e.mixed.label_column = r.String(t, "label_column", "evaluation.mixed");
  }
  return rec;
}

models::train::ModelSpec ParseModelTable(const std::string& text, const std::string& name) {
  toml::table root;
  root.insert("model", ParseToml(text, name));
  return ParseModel(Reader(name), root);
}

Recipe LoadRecipe(const std::filesystem::path& path) {
  return ParseRecipe(io::ReadInputFileAs<RecipeError>(path, io::kRecipeLimits), path.string());
}

}  // namespace underfoot::pipelines
