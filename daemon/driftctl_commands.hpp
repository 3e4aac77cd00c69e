#pragma once
// driftctl: the operator's view of a running driftd, through its shm segment only.
//
// Permission model (docs/operations.md): the segment is created by driftd with queue.mode
// (never world-accessible) and owned by queue.group. Every observing command (status, watch,
// stats, dump-chunk, plot) maps it read-only and so needs only group read (0640 or 0660);
// estop/reset must write the command mailbox and map it read-write, which needs group write
// (0660). driftd validates every mailbox command; driftctl never touches executor state.
//
// Non-RT tool: everything here may allocate and sleep.

#include <cstdio>
#include <string>
#include <vector>

#include "base/process.hpp"
#include "base/result.hpp"
#include "rt/shm_segment.hpp"

namespace drift::daemon {

struct CtlOptions {
  std::string shm_name;                  // segment to open
  std::vector<std::string> joint_names;  // from --config; empty = j0, j1, ...
  double interval_s = 0.5;               // watch refresh period
  int count = 0;                         // watch: refreshes before exiting, 0 = until Ctrl-C
  bool json = false;                     // stats --json
  double timeout_s = 5.0;                // estop/reset: wait for driftd's acknowledgement
  std::string out_dir = ".";             // plot: where the PNGs go
  double window_s = 2.0;                 // plot: recorded window of joint positions
};

// Maps the segment read-only (writable = false) or read-write; errors say what to fix.
Result<rt::ShmSegment> openSegment(const std::string& name, bool writable);

int cmdStatus(const rt::ShmSegment& seg, const CtlOptions& o, std::FILE* out);
int cmdWatch(const rt::ShmSegment& seg, const CtlOptions& o);
int cmdStats(const rt::ShmSegment& seg, const CtlOptions& o, std::FILE* out);
int cmdDumpChunk(const rt::ShmSegment& seg, const CtlOptions& o, std::FILE* out);
// estop / reset through the mailbox; the segment must be mapped writable.
int cmdMailbox(rt::ShmSegment& seg, rt::MailboxCommand cmd, const CtlOptions& o);
// Posts `cmd` to the mailbox and waits for driftd's acknowledgement: 0, or the exit code
// (3 not running, 4 no answer) after printing why. The segment must be mapped writable.
int postMailbox(rt::ShmSegment& seg, rt::MailboxCommand cmd, const char* what, const CtlOptions& o);
// driftctl_record.cpp: record start | stop | status (start/stop need a writable mapping).
int cmdRecord(rt::ShmSegment& seg, const std::string& action, const CtlOptions& o, std::FILE* out);
// driftctl_plot.cpp
int cmdPlot(const rt::ShmSegment& seg, const CtlOptions& o);

std::string jointName(const CtlOptions& o, uint32_t j);
using base::processAlive;  // the owner/writer pid of the segment

}  // namespace drift::daemon
