// The CUDA stream type, named without including CUDA headers (so g++-only code can pass it).
#pragma once

struct CUstream_st;

namespace evo::gpu {

using Stream = CUstream_st*;  // the same type as cudaStream_t

}  // namespace evo::gpu
