// The kernel built for AVX2 (CMakeLists.txt compiles this file with -mavx2 on x86-64, and
// without fused multiply-adds: the same bits as the portable build, at twice its SIMD width).

#if defined(MVPOSE_KERNEL_AVX2)
#define MVPOSE_KERNEL_ENTRIES kAvx2Kernel
#include "geometry/dlt_sii_kernel_impl.h"
#endif
