#pragma once
// Scheduling of Cyclone's own threads (`recv`, `tev`, `dq.*`, `gc`, ...), which Cyclone creates
// itself when a domain is created and which inherit the creating thread's SCHED_OTHER otherwise.
// A HAL thread at SCHED_FIFO that waits for a Cyclone lock held by one of them while CPU hogs
// starve it is a priority inversion; so the domain is created with a Cyclone XML fragment
// (Threads/Thread[@Name]/Scheduling) that gives them SCHED_FIFO (docs/dds.md).
//
// Cyclone 0.10 aborts the process when it cannot create a thread with the configured
// scheduling, so the fragment is only used after a probe thread created the same way was
// allowed. Non-RT setup code only.

#include <string>
#include <vector>

#include "config/hal_dds.hpp"

namespace drift::comms::dds {

using CycloneThreads = std::vector<config::DdsCycloneThread>;

// `<CycloneDDS><Domain Id="any"><Threads>...` with one realtime Thread per entry; "" for none.
std::string cycloneThreadsXml(const CycloneThreads& threads);

// "" when this process may create a thread with SCHED_FIFO `priority` (tried the way Cyclone
// does it: a thread created with explicit scheduling attributes); otherwise why not, e.g.
// "SCHED_FIFO 78 refused: Operation not permitted (no CAP_SYS_NICE, RLIMIT_RTPRIO 0)".
std::string fifoRefusal(int priority);

// Cyclone's configuration string for a domain: the user's sources first (a `file://` URI or
// CYCLONEDDS_URI's value; "" = none), then `fragment`. Cyclone keeps the first Thread element
// of a name, so a thread the user's XML configures keeps the user's settings.
std::string domainConfigString(const std::string& user_sources, const std::string& fragment);

}  // namespace drift::comms::dds
