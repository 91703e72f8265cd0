#include "underfoot/pipelines/recipe_data.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <new>
#include <sstream>
#include <system_error>
#include <unordered_map>

#include "underfoot/io/input_file.hpp"
#include "underfoot/io/names.hpp"
#include "underfoot/io/ros_bag.hpp"
#include "underfoot/io/shown_text.hpp"

namespace underfoot::pipelines {
namespace fs = std::filesystem;

std::uint32_t RunInfo::StreamsPresent() const {
  std::uint32_t bits = 0;
  for (std::size_t s = 0; s < files.size(); ++s) {
    if (files[s]) bits |= 1U << s;
  }
  return bits;
}

namespace {

/// The pattern with {class} filled in (label = "file_name"; no-op otherwise).
std::string WithClass(const std::string& pattern, const std::string& folder) {
  std::string f = pattern;
  const auto at = f.find("{class}");
  if (at != std::string::npos) f.replace(at, 7, folder);
  return f;
}

std::string FileFor(const StreamSpec& s, const std::string& folder, const std::string& id) {
  std::string f = WithClass(s.file_pattern, folder);
  const auto at = f.find("{run}");
  f.replace(at, 5, id);
  return f;
}

/// Whether `name` is prefix + id + suffix with a valid run id; the id is stored in `id`.
bool MatchRunName(const std::string& name, const std::string& prefix, const std::string& suffix, std::string& id) {
  if (name.size() <= prefix.size() + suffix.size() || name.compare(0, prefix.size(), prefix) != 0 ||
      name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0) {
    return false;
  }
  id = name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
  return std::all_of(id.begin(), id.end(),
                     [](char c) { return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '-'; });
}

/// The run ids in `dir` whose files match `pattern` ({run} = [A-Za-z0-9_-]+): file names, or with
/// "<folder>/<file>" (one folder per run) the folders holding that file.
std::vector<std::string> RunIds(const fs::path& dir, const std::string& pattern) {
  const auto slash = pattern.find('/');
  const std::string folder = slash == std::string::npos ? std::string() : pattern.substr(0, slash);
  const std::string file = slash == std::string::npos ? pattern : pattern.substr(slash + 1);
  const bool run_is_folder = folder.find("{run}") != std::string::npos;
  const std::string& part = run_is_folder ? folder : file;
  const auto at = part.find("{run}");
  const std::string prefix = part.substr(0, at), suffix = part.substr(at + 5);
  const fs::path listed = run_is_folder || folder.empty() ? dir : dir / folder;
  std::vector<std::string> ids;
  if (!fs::is_directory(listed)) return ids;
  for (const auto& entry : fs::directory_iterator(listed)) {
    if (run_is_folder ? !entry.is_directory() : !entry.is_regular_file()) continue;
    std::string id;
    if (!MatchRunName(entry.path().filename().string(), prefix, suffix, id)) continue;
    if (run_is_folder && !fs::is_regular_file(entry.path() / file)) continue;
    // A run name from a file or folder name: the one name rule, once, here (it is part of paths and outputs).
    try {
      io::CheckName(id, "run name", entry.path().string());
    } catch (const io::NameError& e) {
      throw DataError(e.what());
    }
    ids.push_back(id);
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

std::size_t FirstRequired(const Recipe& r) {
  for (std::size_t s = 0; s < r.streams.size(); ++s) {
    if (r.streams[s].required) return s;
  }
  return 0;
}

/// Refuses a path built from the recipe's names ({class}, {run}, evaluation.mixed) that leaves the
/// data folder lexically (after normalisation). Symbolic links inside the data folder are the
/// dataset owner's own layout (class folders linked from another disk) and are followed: names
/// cannot hold a separator or "..", so only the owner's links lead elsewhere. `what` says where
/// the path came from.
void CheckInside(const fs::path& data_dir, const fs::path& path, const Recipe& recipe, const std::string& what) {
  const auto escapes = [](const fs::path& rel) { return rel.empty() || *rel.begin() == ".."; };
  const fs::path base = fs::absolute(data_dir).lexically_normal();
  const fs::path full = fs::absolute(path).lexically_normal();
  if (escapes(full.lexically_relative(base))) {
    throw DataError(fmt::format("{}: outside the data folder {} (--data): {} in {} may not lead out of it",
                                io::ShownText(path.string()), data_dir.string(), what, recipe.source.string()));
  }
}

/// Where a class's files are: its folder, or the data folder itself with label = "file_name".
fs::path ClassDir(const Recipe& recipe, const fs::path& data_dir, const std::string& folder) {
  if (recipe.label != LabelSource::kFolder) return data_dir;
  const fs::path dir = data_dir / folder;
  CheckInside(data_dir, dir, recipe, fmt::format("the folder name \"{}\"", io::ShownText(folder)));
  return dir;
}

RunInfo MakeRun(const Recipe& recipe, const fs::path& data_dir, const fs::path& dir, const std::string& folder,
                const std::string& id, std::int32_t label) {
  RunInfo run;
  run.name = folder + "/" + id;
  run.folder = folder;
  run.id = id;
  run.label = label;
  for (const auto& s : recipe.streams) {
    const fs::path p = dir / FileFor(s, folder, id);
    CheckInside(data_dir, p, recipe, fmt::format("streams.{}.file with run \"{}\"", s.name, io::ShownText(id)));
    if (fs::is_regular_file(p)) {
      run.files.emplace_back(p);
    } else {
      run.files.emplace_back(std::nullopt);
    }
  }
  return run;
}

std::string Shown(std::string_view s) {
  std::string out;
  for (const char c : s.substr(0, 40)) {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) {
      out += fmt::format("\\x{:02x}", static_cast<unsigned char>(c));
    } else {
      out += c;
    }
  }
  if (s.size() > 40) out += "...";
  return out;
}

double MedianInterval(const std::vector<double>& time) {
  std::vector<double> dt(time.size() - 1);
  for (std::size_t i = 1; i < time.size(); ++i) dt[i - 1] = time[i] - time[i - 1];
  const auto mid = dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2);
  std::nth_element(dt.begin(), mid, dt.end());
  if (dt.size() % 2 == 1) return *mid;
  const double hi = *mid;
  return (*std::max_element(dt.begin(), mid) + hi) / 2;
}

}  // namespace

void SplitFields(std::string_view line, char delimiter, std::vector<std::string_view>& out) {
  out.clear();
  if (delimiter == ' ') {
    // Runs of blanks separate fields; blanks at either end do not make a field.
    const auto blank = [](char c) { return c == ' ' || c == '\t'; };
    std::size_t pos = 0;
    for (;;) {
      while (pos < line.size() && blank(line[pos])) ++pos;
      if (pos == line.size()) break;
      std::size_t end = pos;
      while (end < line.size() && !blank(line[end])) ++end;
      out.push_back(line.substr(pos, end - pos));
      pos = end;
    }
    if (out.empty()) out.emplace_back();  // a blank line: one empty field, as "" splits at ','
    return;
  }
  for (std::size_t pos = 0;;) {
    const std::size_t end = line.find(delimiter, pos);
    out.push_back(line.substr(pos, end == std::string_view::npos ? std::string_view::npos : end - pos));
    if (end == std::string_view::npos) return;
    pos = end + 1;
  }
}

bool IsMissingCell(std::string_view f) {
  if (f.empty()) return true;
  std::string lower;
  for (const char c : f.substr(0, 5)) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return f.size() <= 4 && (lower == "nan" || lower == "na" || lower == "n/a" || lower == "null" || lower == "none");
}

std::string_view WithoutByteOrderMark(std::string_view text) {
  return text.substr(0, 3) == "\xEF\xBB\xBF" ? text.substr(3) : text;
}

namespace {
std::string DelimiterName(char delimiter) {
  switch (delimiter) {
    case '\t':
      return "a tab";
    case ' ':
      return "blanks";
    default:
      return fmt::format("'{}'", delimiter);
  }
}
}  // namespace

namespace {
/// A bag stream (docs/ros.md): the topic's messages as rows, under the CSV reader's rules (a
/// value that is not finite refuses the bag, or with missing = "skip_row" drops the message and is
/// counted; times must increase; at least 2 samples). A row's `line` is the message's index.
StreamTable ReadBagStreamTable(const fs::path& path, const StreamSpec& spec) {
  io::BagTopic bag;
  try {
    bag = io::ReadBagTopic(path, spec.topic, spec.fields,
                           spec.stamp_from_header ? io::RosStamp::kHeader : io::RosStamp::kReceive);
  } catch (const io::RosError& e) {
    throw DataError(fmt::format("{} (stream {})", e.what(), spec.name));
  }
  StreamTable t;
  t.columns.assign(spec.channels.size(), {});
  const std::string where = fmt::format("{}: topic {}", path.string(), io::ShownText(spec.topic));
  for (std::size_t row = 0; row < bag.time.size(); ++row) {
    const std::size_t message = bag.index[row];
    bool finite = std::isfinite(bag.time[row]);
    std::size_t bad = 0;
    for (std::size_t c = 0; c < spec.channels.size() && finite; ++c) {
      if (!std::isfinite(bag.columns[c][row])) {
        finite = false;
        bad = c;
      }
    }
    if (!finite) {
      if (spec.skip_missing_rows) {
        if (t.skipped_rows++ == 0) t.first_skipped_line = message;
        continue;
      }
      throw DataError(fmt::format(
          "{}, message {}: {} is not a finite number (missing = \"skip_row\" drops such "
          "messages)",
          where, message,
          std::isfinite(bag.time[row]) ? fmt::format("field {} (channel {})", spec.fields[bad], spec.channels[bad])
                                       : std::string("its time")));
    }
    if (!t.time.empty() && !(bag.time[row] > t.time.back())) {
      throw DataError(fmt::format("{}, message {}: time {:.9f} does not increase (previous message {:.9f}){}", where,
                                  message, bag.time[row], t.time.back(),
                                  spec.stamp_from_header
                                      ? "; stamp = \"receive\" reads the bag's receive times instead of header stamps"
                                      : ""));
    }
    t.time.push_back(bag.time[row]);
    for (std::size_t c = 0; c < spec.channels.size(); ++c) t.columns[c].push_back(bag.columns[c][row]);
    t.lines.push_back(message);
  }
  if (t.time.size() < 2) {
    throw DataError(fmt::format("{}: fewer than 2 samples{}", where,
                                t.skipped_rows > 0
                                    ? fmt::format(" ({} messages skipped for a missing value)", t.skipped_rows)
                                    : std::string()));
  }
  return t;
}
}  // namespace

StreamTable ReadStreamTable(const fs::path& path, const StreamSpec& spec, const std::string* label_column,
                            bool& has_label) {
  if (spec.IsBag()) {
    has_label = false;  // a bag's topics carry no label column
    return ReadBagStreamTable(path, spec);
  }
  const std::string& time_column = spec.time_column;
  const std::vector<std::string>& channels = spec.channels;
  const std::string text = io::ReadInputFileAs<DataError>(path, io::kRecordingCsvLimits);
  std::string_view rest = WithoutByteOrderMark(text);  // a UTF-8 byte-order mark is not part of the header
  const char delim = spec.delimiter;
  std::size_t line_no = 0;
  const auto next_line = [&](std::string_view& line) {
    if (rest.empty()) return false;
    const std::size_t nl = rest.find('\n');
    line = rest.substr(0, nl);
    rest = nl == std::string_view::npos ? std::string_view{} : rest.substr(nl + 1);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    ++line_no;
    return true;
  };
  // Empty lines and '#' comments carry no sample and no header, as on a live input.
  const auto skipped = [](std::string_view line) { return line.empty() || line.front() == '#'; };
  const auto trim_trailing = [&](std::string_view line) {
    if (spec.trailing_delimiter && !line.empty() && line.back() == delim) line.remove_suffix(1);
    return line;
  };
  std::vector<std::string> names;
  std::vector<std::string_view> fields;
  std::size_t header_line = 0;  // 0: the recipe's columns stand for the header
  if (!spec.columns.empty()) {
    names = spec.columns;
  } else {
    std::string_view header;
    if (rest.empty()) throw DataError(fmt::format("{}:1: empty file (a header line was expected)", path.string()));
    do {
      if (!next_line(header))
        throw DataError(fmt::format("{}:{}: no header line (the file holds no line that is not empty or a # comment)",
                                    path.string(), line_no + 1));
    } while (skipped(header));
    header_line = line_no;
    SplitFields(trim_trailing(header), delim, fields);
    for (const auto f : fields) names.emplace_back(f);
    {
      // A first line of numbers is data: read as a header, its row would be lost.
      const bool numbers = std::all_of(names.begin(), names.end(), [](const std::string& h) {
        double v = 0.0;
        const auto [ptr, ec] = std::from_chars(h.data(), h.data() + h.size(), v);
        return !h.empty() && ptr == h.data() + h.size() && ec == std::errc();
      });
      if (numbers) {
        throw DataError(fmt::format(
            "{}:{}: the first line holds numbers, not column names: a file without a header row needs its columns "
            "named in the recipe (streams.{}.columns = [\"{}\", ...], in the file's order)",
            path.string(), header_line, spec.name, time_column));
      }
    }
    if (names.size() == 1 && delim != ' ' && header.find(delim) == std::string_view::npos) {
      for (const char other : {',', ';', '\t', '|'}) {
        if (other != delim && header.find(other) != std::string_view::npos)
          throw DataError(
              fmt::format("{}:{}: one column in the header, which holds {}: set streams.{}.delimiter to "
                          "the file's separator (it is {})",
                          path.string(), header_line, DelimiterName(other), spec.name, DelimiterName(delim)));
      }
    }
    {
      // A column is found by its name: a name twice in the header is ambiguous, refused.
      std::unordered_map<std::string_view, std::size_t> seen;  // name -> line column of its first character
      for (const auto f : fields) {
        const std::size_t column = static_cast<std::size_t>(f.data() - header.data()) + 1;
        const auto [at, fresh] = seen.emplace(f, column);
        if (!fresh) {
          throw DataError(fmt::format("{}:{}:{}: column '{}' appears twice in the header (first at column {})",
                                      path.string(), header_line, column, Shown(f), at->second));
        }
      }
    }
  }
  const auto find = [&](const std::string& n) -> std::optional<std::size_t> {
    const auto it = std::find(names.begin(), names.end(), n);
    if (it == names.end()) return std::nullopt;
    return static_cast<std::size_t>(it - names.begin());
  };
  const auto need = [&](const std::string& n) {
    const auto c = find(n);
    if (!c) {
      std::string all;
      for (const auto& h : names) all += (all.empty() ? "" : ", ") + Shown(h);
      throw DataError(
          fmt::format("{}:{}: no column \"{}\" in the header (columns: {})", path.string(), header_line, n, all));
    }
    return *c;
  };
  // Field index -> role: -2 ignored, -1 time, >= 0 channel, kLabel label.
  constexpr int kLabel = 1 << 20;
  std::vector<int> role(names.size(), -2);
  role[need(time_column)] = -1;
  for (std::size_t c = 0; c < channels.size(); ++c) role[need(channels[c])] = static_cast<int>(c);
  has_label = false;
  if (label_column != nullptr) {
    if (const auto c = find(*label_column)) {
      role[*c] = kLabel;
      has_label = true;
    }
  }
  StreamTable t;
  t.columns.resize(channels.size());
  std::vector<double> row(channels.size());
  std::string_view line;
  while (next_line(line)) {
    if (skipped(line)) continue;
    line = trim_trailing(line);
    SplitFields(line, delim, fields);
    if (fields.size() != names.size()) {
      const bool ends_in_delimiter = delim != ' ' && !spec.trailing_delimiter && !line.empty() && line.back() == delim;
      throw DataError(fmt::format(
          "{}:{}: {} fields where the {} has {}{}", path.string(), line_no, fields.size(),
          spec.columns.empty() ? "header" : fmt::format("recipe's streams.{}.columns", spec.name), names.size(),
          ends_in_delimiter && fields.size() == names.size() + 1
              ? fmt::format(" (the row ends in a delimiter: if the logger writes one after every row, set "
                            "streams.{}.trailing_delimiter = true)",
                            spec.name)
              : std::string()));
    }
    double time = 0.0;
    bool missing = false;
    std::string_view label;
    for (std::size_t field = 0; field < fields.size() && !missing; ++field) {
      const int r = role[field];
      if (r == -2) continue;
      const std::string_view f = fields[field];
      if (r == kLabel) {
        label = f;
        continue;
      }
      double v = 0.0;
      const auto [ptr, ec] = std::from_chars(f.data(), f.data() + f.size(), v);
      const bool number = ec == std::errc() && ptr == f.data() + f.size() && !f.empty();
      if (spec.skip_missing_rows && ((!number && IsMissingCell(f)) || (number && !std::isfinite(v)))) {
        missing = true;  // the row is dropped whole: one missing cell leaves no sample of the stream
        break;
      }
      if (!number) {
        throw DataError(fmt::format("{}:{}: column {}: \"{}\" is not a number{}", path.string(), line_no, names[field],
                                    Shown(f),
                                    !spec.columns.empty() && t.time.empty() && f == names[field]
                                        ? fmt::format(" (the file has a header row: without streams.{}.columns its "
                                                      "columns are found by name)",
                                                      spec.name)
                                    : IsMissingCell(f) ? fmt::format(" (a missing value: with streams.{}.missing = "
                                                                     "\"skip_row\" such rows are dropped and counted)",
                                                                     spec.name)
                                                       : std::string()));
      }
      if (!std::isfinite(v)) {
        throw DataError(
            fmt::format("{}:{}: column {}: {} is not a finite value (a missing value: with streams.{}.missing "
                        "= \"skip_row\" such rows are dropped and counted)",
                        path.string(), line_no, names[field], Shown(f), spec.name));
      }
      if (r == -1) {
        time = v * spec.time_scale;  // seconds (streams.*.time_unit)
      } else {
        row[static_cast<std::size_t>(r)] = v;
      }
    }
    if (missing) {
      if (t.skipped_rows++ == 0) t.first_skipped_line = line_no;
      continue;
    }
    if (!t.time.empty() && !(time > t.time.back())) {
      throw DataError(fmt::format("{}:{}: column {}: time {} does not increase (previous row {})", path.string(),
                                  line_no, time_column, time, t.time.back()));
    }
    t.time.push_back(time);
    for (std::size_t c = 0; c < channels.size(); ++c) t.columns[c].push_back(row[c]);
    if (has_label) t.labels.emplace_back(label);
    t.lines.push_back(line_no);
  }
  if (t.time.size() < 2)
    throw DataError(fmt::format(
        "{}: fewer than 2 samples{}", path.string(),
        t.skipped_rows > 0 ? fmt::format(" ({} rows skipped for a missing value)", t.skipped_rows) : std::string()));
  return t;
}

std::vector<RunInfo> DiscoverRuns(const Recipe& recipe, const fs::path& data_dir) {
  if (!fs::is_directory(data_dir)) throw DataError(fmt::format("{}: not a directory (--data)", data_dir.string()));
  const auto& lead = recipe.streams[FirstRequired(recipe)];
  std::vector<RunInfo> runs;
  const auto complete = [&](const RunInfo& run) {
    for (std::size_t s = 0; s < recipe.streams.size(); ++s) {
      if (!run.files[s] && recipe.streams[s].required) return false;  // lacks a required stream: not a run
    }
    return true;
  };
  if (recipe.label == LabelSource::kColumn) {
    // Labels come per sample: every matching file in the data folder is a run of no single class.
    for (const auto& id : RunIds(data_dir, lead.file_pattern)) {
      RunInfo run = MakeRun(recipe, data_dir, data_dir, ".", id, -1);
      run.name = id;
      if (complete(run)) runs.push_back(std::move(run));
    }
    if (runs.empty())
      throw DataError(fmt::format("{}: no run (no file matches {})", data_dir.string(), lead.file_pattern));
    return runs;
  }
  for (std::size_t c = 0; c < recipe.classes.size(); ++c) {
    const fs::path dir = ClassDir(recipe, data_dir, recipe.classes[c]);
    if (!fs::is_directory(dir)) {
      throw DataError(fmt::format("{}: no folder for class {} (dataset.classes in {})", dir.string(), recipe.classes[c],
                                  recipe.source.string()));
    }
    std::size_t found = 0;
    const std::string lead_pattern = WithClass(lead.file_pattern, recipe.classes[c]);
    for (const auto& id : RunIds(dir, lead_pattern)) {
      RunInfo run = MakeRun(recipe, data_dir, dir, recipe.classes[c], id, static_cast<std::int32_t>(c));
      if (!complete(run)) continue;
      runs.push_back(std::move(run));
      ++found;
    }
    if (found == 0) {
      throw DataError(
          fmt::format("{}: no run of class {} (no file matches {})", dir.string(), recipe.classes[c], lead_pattern));
    }
  }
  return runs;
}

RunInfo FindRun(const Recipe& recipe, const fs::path& data_dir, const std::string& folder, const std::string& id) {
  const fs::path dir = ClassDir(recipe, data_dir, folder);
  RunInfo run = MakeRun(recipe, data_dir, dir, folder, id, -1);
  for (std::size_t s = 0; s < recipe.streams.size(); ++s) {
    if (recipe.streams[s].required && !run.files[s]) {
      throw DataError(fmt::format("{}: missing (run {} needs its {} stream)",
                                  (dir / FileFor(recipe.streams[s], folder, id)).string(), run.name,
                                  recipe.streams[s].name));
    }
  }
  return run;
}

std::vector<RunInfo> FindRunsIn(const Recipe& recipe, const fs::path& folder) {
  if (!fs::is_directory(folder)) throw DataError(fmt::format("{}: not a directory", folder.string()));
  const auto& lead = recipe.streams[FirstRequired(recipe)];
  const std::string folder_name = fs::absolute(folder).lexically_normal().filename().string();
  std::int32_t folder_class = -1;
  if (recipe.label == LabelSource::kFolder) {
    const auto it = std::find(recipe.classes.begin(), recipe.classes.end(), folder_name);
    if (it != recipe.classes.end()) folder_class = static_cast<std::int32_t>(it - recipe.classes.begin());
  }
  std::vector<RunInfo> runs;
  const auto add = [&](const fs::path& dir, const std::string& class_name, const std::string& id, std::int32_t label) {
    RunInfo run = MakeRun(recipe, dir, dir, class_name, id, label);
    run.folder = folder_name;
    run.name = label >= 0 ? recipe.classes[static_cast<std::size_t>(label)] + "/" + id : folder_name + "/" + id;
    for (std::size_t s = 0; s < recipe.streams.size(); ++s) {
      if (recipe.streams[s].required && !run.files[s]) return;
    }
    runs.push_back(std::move(run));
  };
  const auto slash = lead.file_pattern.find('/');
  if (slash != std::string::npos && lead.file_pattern.substr(0, slash).find("{run}") != std::string::npos) {
    // Folder per run: `folder` may be the run's own folder.
    const std::string file = lead.file_pattern.substr(slash + 1);
    if (fs::is_regular_file(folder / WithClass(file, ""))) {
      const fs::path parent = fs::absolute(folder).lexically_normal().parent_path();
      std::int32_t parent_class = -1;
      if (recipe.label == LabelSource::kFolder) {
        const auto it = std::find(recipe.classes.begin(), recipe.classes.end(), parent.filename().string());
        if (it != recipe.classes.end()) parent_class = static_cast<std::int32_t>(it - recipe.classes.begin());
      }
      try {
        io::CheckName(folder_name, "run name", folder.string());
      } catch (const io::NameError& e) {
        throw DataError(e.what());
      }
      RunInfo run;
      run.id = folder_name;
      run.label = parent_class;
      run.folder = parent.filename().string();
      run.name =
          (parent_class >= 0 ? recipe.classes[static_cast<std::size_t>(parent_class)] : run.folder) + "/" + folder_name;
      bool complete = true;
      for (const auto& st : recipe.streams) {
        const std::string f = st.file_pattern.substr(st.file_pattern.find('/') + 1);
        const fs::path p = folder / f;
        if (fs::is_regular_file(p)) {
          run.files.emplace_back(p);
        } else {
          run.files.emplace_back(std::nullopt);
          complete = complete && !st.required;
        }
      }
      if (complete) return {run};
    }
  }
  if (recipe.label == LabelSource::kFileName) {
    for (std::size_t c = 0; c < recipe.classes.size(); ++c) {
      for (const auto& id : RunIds(folder, WithClass(lead.file_pattern, recipe.classes[c]))) {
        add(folder, recipe.classes[c], id, static_cast<std::int32_t>(c));
      }
    }
  } else {
    for (const auto& id : RunIds(folder, lead.file_pattern)) add(folder, folder_name, id, folder_class);
  }
  std::sort(runs.begin(), runs.end(), [](const RunInfo& a, const RunInfo& b) { return a.id < b.id; });
  return runs;
}

double CheckedStreamRate(const Recipe& recipe, std::size_t stream, const fs::path& file, double rate_hz) {
  const auto& spec = recipe.streams[stream];
  if (rate_hz * recipe.window_s < 2.0) {
    throw DataError(
        fmt::format("{}: stream {} at {:.4g} Hz has fewer than 2 samples in a {} s window (windows.length_s in {}); "
                    "its time column was read in {} "
                    "(streams.{}.time_unit = \"{}\"{}): if it counts {}, set time_unit to match",
                    file.string(), spec.name, rate_hz, recipe.window_s, recipe.source.string(),
                    spec.time_unit == "s"    ? "seconds"
                    : spec.time_unit == "ms" ? "milliseconds"
                    : spec.time_unit == "us" ? "microseconds"
                                             : "nanoseconds",
                    spec.name, spec.time_unit, spec.time_unit == "s" ? ", the default" : "",
                    spec.time_unit == "s" ? "milliseconds, microseconds or nanoseconds (\"ms\", \"us\", \"ns\")"
                                          : "another unit (\"s\", \"ms\", \"us\", \"ns\")"));
  }
  return rate_hz;
}

namespace {

RunSignals LoadRunUnguarded(const Recipe& recipe, const RunInfo& run, const LoadOptions& options) {
  const std::string* label_column = options.label_column;
  RunSignals out;
  out.info = run;
  out.streams_present = run.StreamsPresent();
  out.rate_hz = recipe.clock_rate_hz;
  out.streams.resize(recipe.streams.size());
  struct Loaded {
    StreamTable table;
    double period = 0.0;
    bool has_label = false;
  };
  std::vector<std::optional<Loaded>> loaded(recipe.streams.size());
  double t0 = -INFINITY, t1 = INFINITY;
  for (std::size_t s = 0; s < recipe.streams.size(); ++s) {
    if (!run.files[s]) continue;
    const auto& spec = recipe.streams[s];
    Loaded l;
    l.table = ReadStreamTable(*run.files[s], spec, label_column, l.has_label);
    const double measured = 1.0 / MedianInterval(l.table.time);
    const double expected = !options.rate_hz.empty() ? options.rate_hz[s] : spec.rate_hz ? *spec.rate_hz : measured;
    if ((spec.rate_hz || !options.rate_hz.empty()) && std::fabs(measured - expected) > 0.05 * expected) {
      if (!options.rate_hz.empty()) {
        throw DataError(fmt::format(
            "{}: measured rate {:.4g} Hz differs from the model's {:.4g} Hz for stream {} by more than 5 % (the "
            "model was trained on {} at that rate; time_unit \"{}\")",
            run.files[s]->string(), measured, expected, spec.name, spec.name, spec.time_unit));
      }
      throw DataError(fmt::format(
          "{}: measured rate {:.4g} Hz differs from streams.{}.rate_hz = {} by more than 5 % ({}:{})",
          run.files[s]->string(), measured, spec.name, *spec.rate_hz, recipe.source.string(), spec.rate_line));
    }
    l.period = 1.0 / CheckedStreamRate(recipe, s, *run.files[s], expected);
    out.streams[s].measured_rate_hz = measured;
    out.streams[s].samples = l.table.time.size();
    out.streams[s].skipped_rows = l.table.skipped_rows;
    if (!options.required_clock || spec.required) {
      t0 = std::max(t0, l.table.time.front());
      t1 = std::min(t1, l.table.time.back());
    }
    loaded[s] = std::move(l);
  }
  if (!(t1 > t0)) {
    throw DataError(fmt::format("run {}: its {}streams do not overlap in time", run.name,
                                options.required_clock ? "required " : ""));
  }
  out.t0 = t0;
  // The clock's size, bounded by the run's input before anything is allocated (docs/recipes.md, Bounds).
  std::size_t input_samples = 0;
  for (const auto& l : loaded) input_samples += l ? l->table.time.size() : 0;
  const std::size_t channels = std::max<std::size_t>(recipe.channel_names.size(), 1);
  const std::size_t by_input = std::max(kClockSamplesFloor, kClockSamplesPerInputSample * input_samples);
  const std::size_t bound = std::min(by_input, kMaxRunValues / channels);
  const double clock_samples = std::floor((t1 - t0) * out.rate_hz + 1e-9) + 1;
  if (!(clock_samples <= static_cast<double>(bound))) {
    throw DataError(
        fmt::format("run {}: its streams overlap for {:.6g} s, which at clock.rate_hz = {} Hz is {:.6g} clock samples; "
                    "at most {} are allowed "
                    "({}) ({}:{}: clock.rate_hz; docs/recipes.md, Bounds)",
                    run.name, t1 - t0, recipe.clock_rate_hz, clock_samples, bound,
                    bound == by_input ? fmt::format("max({}, {} x the run's {} input samples)", kClockSamplesFloor,
                                                    kClockSamplesPerInputSample, input_samples)
                                      : fmt::format("{} values / {} channels", kMaxRunValues, channels),
                    recipe.source.string(), recipe.clock_rate_line));
  }
  out.length = static_cast<std::size_t>(clock_samples);
  const std::size_t n = out.length;
  out.valid.assign(n, 1);
  out.valid_required.assign(n, 1);
  out.channels.resize(recipe.channel_names.size());
  if (label_column != nullptr) out.labels.assign(n, -1);
  bool labels_found = false;

  std::size_t channel_base = 0;
  for (std::size_t s = 0; s < recipe.streams.size(); ++s) {
    const auto& spec = recipe.streams[s];
    if (loaded[s]) {
      const StreamTable& t = loaded[s]->table;
      const double gap = 3.0 * loaded[s]->period;
      // Clock sample k lies in [t_i, t_{i+1}); i advances monotonically. With the prediction clock an
      // optional stream may begin after the clock and end before it: outside its samples it is invalid.
      std::vector<std::size_t> seg(n);
      std::vector<std::uint8_t> outside(n, 0);
      const bool clip = options.required_clock && !spec.required;
      std::size_t i = 0;
      for (std::size_t k = 0; k < n; ++k) {
        const double tk = out.Time(k);
        while (i + 1 < t.time.size() && t.time[i + 1] <= tk) ++i;
        seg[k] = i;
        bool bad = i + 1 < t.time.size() && t.time[i + 1] - t.time[i] > gap && tk > t.time[i];
        if (clip && (tk < t.time.front() || tk > t.time.back())) {
          outside[k] = 1;
          bad = true;
        }
        if (bad) {
          out.valid[k] = 0;
          if (spec.required) out.valid_required[k] = 0;
        }
      }
      for (std::size_t i2 = 1; i2 < t.time.size(); ++i2) {
        if (t.time[i2] - t.time[i2 - 1] > gap) ++out.streams[s].gaps;
      }
      for (std::size_t c = 0; c < spec.channels.size(); ++c) {
        const auto& x = t.columns[c];
        auto& y = out.channels[channel_base + c];
        y.resize(n);
        for (std::size_t k = 0; k < n; ++k) {
          const std::size_t j = seg[k];
          if (outside[k] != 0) {
            y[k] = 0.0;  // never read: no window of the view that needs this stream holds it
          } else if (recipe.clock_method == ClockMethod::kHold || j + 1 >= t.time.size()) {
            y[k] = x[j];
          } else {
            // np.interp: slope (fp[j+1]-fp[j])/(xp[j+1]-xp[j]) times (x - xp[j]) plus fp[j].
            const double slope = (x[j + 1] - x[j]) / (t.time[j + 1] - t.time[j]);
            y[k] = slope * (out.Time(k) - t.time[j]) + x[j];
          }
        }
      }
      if (label_column != nullptr && loaded[s]->has_label && !labels_found) {
        labels_found = true;
        std::vector<std::int32_t> row_label(t.labels.size(), -1);
        for (std::size_t r = 0; r < t.labels.size(); ++r) {
          if (t.labels[r].empty()) continue;
          const auto it = std::find(recipe.classes.begin(), recipe.classes.end(), t.labels[r]);
          if (it == recipe.classes.end()) {
            throw DataError(fmt::format("{}:{}: column {}: \"{}\" is not one of the recipe's classes",
                                        run.files[s]->string(), t.lines[r], *label_column, Shown(t.labels[r])));
          }
          row_label[r] = static_cast<std::int32_t>(it - recipe.classes.begin());
        }
        for (std::size_t k = 0; k < n; ++k) out.labels[k] = outside[k] != 0 ? -1 : row_label[seg[k]];
      }
    } else if (spec.required) {
      throw DataError(fmt::format("run {}: its {} stream (required) is missing", run.name, spec.name));
    } else if (options.required_clock) {
      std::fill(out.valid.begin(), out.valid.end(), 0);  // the full view cannot use this run
    }
    channel_base += spec.channels.size();
  }
  if (label_column != nullptr && !labels_found && !options.label_optional) {
    throw DataError(fmt::format("run {}: no stream file has the label column \"{}\"", run.name, *label_column));
  }
  // Derived channels, in recipe order (each may use the ones above it).
  const std::uint32_t required = recipe.RequiredStreams();
  for (std::size_t d = 0; d < recipe.derived.size(); ++d) {
    const std::size_t ch = recipe.num_stream_channels + d;
    if ((recipe.channel_streams[ch] & out.streams_present) != recipe.channel_streams[ch]) continue;
    const bool needs_only_required = (recipe.channel_streams[ch] & ~required) == 0;
    std::vector<std::span<const double>> views;
    for (const auto& c : out.channels) views.emplace_back(c);
    auto& y = out.channels[ch];
    y.resize(n);
    recipe.derived[d].expression.Evaluate(views, y);
    for (std::size_t k = 0; k < n; ++k) {
      if (!std::isfinite(y[k])) {
        out.valid[k] = 0;
        if (needs_only_required) out.valid_required[k] = 0;
        y[k] = 0.0;  // as live: segments over invalid samples are dropped; only a segmenter key reads it
      }
    }
  }
  return out;
}

}  // namespace

RunSignals LoadRun(const Recipe& recipe, const RunInfo& run, const LoadOptions& options) {
  try {
    return LoadRunUnguarded(recipe, run, options);
  } catch (const std::bad_alloc&) {
    throw DataError(
        fmt::format("run {}: out of memory while reading and resampling it onto the clock ({} Hz, {} channels)",
                    run.name, recipe.clock_rate_hz, recipe.channel_names.size()));
  }
}

RunSignals LoadRun(const Recipe& recipe, const RunInfo& run, const std::string* label_column) {
  LoadOptions options;
  options.label_column = label_column;
  return LoadRun(recipe, run, options);
}

}  // namespace underfoot::pipelines
