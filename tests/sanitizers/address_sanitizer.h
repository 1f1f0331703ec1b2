#pragma once

// Whether this build runs under AddressSanitizer (scripts/sanitize.sh): its allocator replaces
// malloc, so tests of glibc's allocator or of resident memory measure something else there.

namespace mvpose::testing {

#if defined(__SANITIZE_ADDRESS__)  // gcc
inline constexpr bool kAddressSanitizer = true;
#elif defined(__has_feature)  // clang
#if __has_feature(address_sanitizer)
inline constexpr bool kAddressSanitizer = true;
#else
inline constexpr bool kAddressSanitizer = false;
#endif
#else
inline constexpr bool kAddressSanitizer = false;
#endif

}  // namespace mvpose::testing
