#pragma once
#include "base/result.hpp"  // IWYU pragma: export
