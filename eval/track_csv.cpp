// Track files: reading with located errors, writing atomically (format in track_score.h).
#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <system_error>
#include <utility>

#include "eval/eval_internal.h"
#include "eval/track_score.h"

namespace palsim::eval {

namespace {

std::string trim(const std::string& s) {
  std::size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t' || s[e - 1] == '\r')) --e;
  return s.substr(b, e - b);
}

bool parseInt64(const std::string& s, std::int64_t* out) {
  if (s.empty()) return false;
  const char* b = s.data();
  if (*b == '+') ++b;
  const auto [p, ec] = std::from_chars(b, s.data() + s.size(), *out);
  return ec == std::errc() && p == s.data() + s.size();
}

bool parseFinite(const std::string& s, double* out) {
  if (s.empty()) return false;
  const char* b = s.data();
  if (*b == '+') ++b;
  const auto [p, ec] = std::from_chars(b, s.data() + s.size(), *out);
  return ec == std::errc() && p == s.data() + s.size() && std::isfinite(*out);
}

std::vector<TrackObservation> readTracks(const std::string& path, const SequenceTruth* truth) {
  std::ifstream in(path);
  if (!in) throw TrackFileError(path + ": cannot open the track file");
  std::vector<TrackObservation> out;
  std::map<std::pair<std::int64_t, std::int64_t>, int> seen;  // (t_ns, track_id) -> line
  std::string raw;
  int line_no = 0;
  auto fail = [&](const std::string& what) {
    throw TrackFileError(path + ": line " + std::to_string(line_no) + ": " + what);
  };
  while (std::getline(in, raw)) {
    ++line_no;
    const std::string line = trim(raw);
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> fields;
    std::stringstream ss(line);
    std::string f;
    while (std::getline(ss, f, ',')) fields.push_back(trim(f));
    if (!line.empty() && line.back() == ',') fields.push_back("");
    if (fields.size() != 4 && fields.size() != 5)
      fail("expected 4 or 5 comma-separated columns (t_ns,track_id,u,v[,status]), got " +
           std::to_string(fields.size()));
    TrackObservation o;
    o.line = line_no;
    if (!parseInt64(fields[0], &o.t_ns)) fail("t_ns: expected an integer time stamp [ns], got '" + fields[0] + "'");
    if (!parseInt64(fields[1], &o.track_id)) fail("track_id: expected an integer, got '" + fields[1] + "'");
    if (!parseFinite(fields[2], &o.px.x())) fail("u: expected a finite number [px], got '" + fields[2] + "'");
    if (!parseFinite(fields[3], &o.px.y())) fail("v: expected a finite number [px], got '" + fields[3] + "'");
    if (fields.size() == 5) {
      std::int64_t code = -1;
      if (!parseInt64(fields[4], &code) || code < 0 || code > 99)
        fail("status: expected 0 (kept) or 1..99 (removed by outlier rejection, the stage's code), got '" +
             fields[4] + "'");
      o.code = int(code);
      o.status = code == 0 ? ObservationStatus::kKept : ObservationStatus::kRemoved;
    }
    if (truth && !truth->frameIndex(o.t_ns))
      fail("t_ns " + std::to_string(o.t_ns) + " is not the stamp of an image of " +
           (std::filesystem::path(truth->root()) / "mav0/cam0/data.csv").string());
    const auto [it, inserted] = seen.emplace(std::make_pair(o.t_ns, o.track_id), line_no);
    if (!inserted)
      fail("track " + std::to_string(o.track_id) + " already has an observation at t_ns " + std::to_string(o.t_ns) +
           " (line " + std::to_string(it->second) + ")");
    out.push_back(o);
  }
  if (in.bad()) throw TrackFileError(path + ": read error");
  return out;
}

}  // namespace

std::vector<TrackObservation> readTrackCsv(const std::string& path) { return readTracks(path, nullptr); }

std::vector<TrackObservation> readTrackCsv(const std::string& path, const SequenceTruth& truth) {
  return readTracks(path, &truth);
}

void writeTrackCsv(const std::string& path, const std::vector<TrackObservation>& observations) {
  std::string s = "#t_ns,track_id,u,v,status\n";
  s.reserve(s.size() + observations.size() * 48);
  for (const TrackObservation& o : observations) {
    s += std::to_string(o.t_ns);
    s += ',';
    s += std::to_string(o.track_id);
    s += ',';
    s += internal::shortest(o.px.x());
    s += ',';
    s += internal::shortest(o.px.y());
    s += ',';
    s += std::to_string(o.status == ObservationStatus::kRemoved ? std::max(o.code, 1) : 0);
    s += '\n';
  }
  internal::writeFileAtomic(path, s);
}

}  // namespace palsim::eval
