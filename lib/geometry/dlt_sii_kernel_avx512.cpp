// The kernel built for AVX-512 (CMakeLists.txt compiles this file with AVX-512 F, VL, DQ and BW
// on x86-64, and without fused multiply-adds: the same bits as the portable build, in registers
// of 16 floats).

#if defined(MVPOSE_KERNEL_AVX512)
#define MVPOSE_KERNEL_ENTRIES kAvx512Kernel
#include "geometry/dlt_sii_kernel_impl.h"
#endif
