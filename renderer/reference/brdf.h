// The BRDF lives in renderer/technique/brdf.h (namespace brdf); the CPU paths call it
// reference::, the name it had when only the reference used it.
#pragma once

#include "renderer/technique/brdf.h"

namespace arealight {
namespace reference = brdf;
}  // namespace arealight
