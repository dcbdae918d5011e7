/* The device's yardstick for scripts/bench_throughput.py: a float4 fill of
 * an image, one texel per work-item.  Writing 16 bytes a texel is the least
 * any shade kernel does (its colour output), so shade time / fill time says
 * how far a shade variant is from what the device's memory allows.
 *
 * out: (n,) float4, every element set to value.
 */
__kernel void fill_float4(__global float4 *out, const float4 value, const int n)
{
    int i = get_global_id(0);
    if (i < n)
        out[i] = value;
}
