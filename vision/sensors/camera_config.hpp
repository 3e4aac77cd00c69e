#pragma once
// The camera runtime's configuration types. `cameras:` is parsed and validated by
// config::loadConfig() (config/cameras.hpp); the cameras take the typed list.

#include "config/cameras.hpp"
#include "config/config.hpp"

namespace drift::vision {

using config::kMaxCameraNameLength;
using config::ResizeMode;
using config::toString;
using CameraConfig = config::CameraConfig;
using SourceType = config::CameraSourceType;
using SourceConfig = config::CameraSourceConfig;
using PreprocessConfig = config::CameraPreprocessConfig;
using ReopenConfig = config::CameraReopenConfig;

}  // namespace drift::vision
