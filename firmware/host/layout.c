/* The core's struct layouts, for a host binding that mirrors them (maglev_bringup.device.firmware
 * checks its ctypes structures against these at load). */
#include <stddef.h>

#include "../core/device.h"

size_t mlv_layout_frame(void) { return sizeof(mlv_frame); }
size_t mlv_layout_decoder(void) { return sizeof(mlv_decoder); }
size_t mlv_layout_decoder_stats(void) { return offsetof(mlv_decoder, stats); }
size_t mlv_layout_config(void) { return sizeof(mlv_device_config); }
size_t mlv_layout_device(void) { return sizeof(mlv_device); }
size_t mlv_layout_device_outputs(void) { return offsetof(mlv_device, outputs); }
size_t mlv_layout_device_counts(void) { return offsetof(mlv_device, counts); }
size_t mlv_layout_device_tx(void) { return offsetof(mlv_device, tx); }
