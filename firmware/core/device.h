/*
 * The DAQ's device logic (docs/hardware.md, "The timing contract"), independent of the hardware.
 *
 * The hardware layer owns the clock, the converters and the link; it calls in with what happened
 * and acts on the flags that come back:
 *
 *   - every received frame (mlv_decoder) goes to mlv_device_on_frame;
 *   - every period of its tick timer (1 / rate) calls mlv_device_on_period;
 *   - MLV_TICK back: a tick began (the outputs for it are already in d->outputs): sample every
 *     A/D channel now and pass the codes to mlv_device_sample;
 *   - MLV_CLOCK_START back: the start handshake ended; restart the tick timer now, so that the next
 *     period (the next tick) is one period on;
 *   - MLV_TX back: d->tx holds one frame (d->tx_length bytes) to send before the next call;
 *   - d->outputs holds the D/A code of every coil in force: write them to the power stages after
 *     every call.
 *
 * Ticks, the watchdog and the start handshake:
 *
 *   - After the first START the device steps config.handshake_ticks ticks in lockstep: it samples
 *     tick 0 and sends it (again every config.resend_periods periods) until tick 0's COMMAND comes,
 *     takes it and samples tick 1 at once, and so on; the last one's answer starts its clock.
 *   - next_tick actuation: the COMMAND of tick k is latched at tick k + 1 and held one period;
 *     on_arrival: it is applied when it arrives.  A COMMAND not there by the next tick is a missed
 *     deadline (counted, the previous outputs held); when it comes it is late and dropped.
 *   - The watchdog: while streaming, config.watchdog_ticks ticks in a row without a command in time
 *     switch the outputs off (config.startup_ticks until config.arm_commands commands have come in
 *     time) and latch them off until STOP: a rig that has dropped is not lifted again by the next
 *     command of a loop that wound up meanwhile.  In the handshake, once a command has been taken
 *     (the outputs are a command's: the rig may be off its pads), config.handshake_watchdog_periods
 *     periods without the next answer do the same: a host that dies there leaves no coil on.
 *   - STOP (the landing): the outputs go off at once, the stream stops; the ticks go on.  The next
 *     START streams again from the current tick with the watchdog reset (the handshake is once).
 */
#ifndef MAGLEV_DAQ_DEVICE_H
#define MAGLEV_DAQ_DEVICE_H

#include "protocol.h"

#define MLV_MAX_CHANNELS 64u
#define MLV_MAX_COILS 64u

enum mlv_actuation { MLV_NEXT_TICK = 0, MLV_ON_ARRIVAL = 1 };
enum mlv_mode { MLV_IDLE = 0, MLV_HANDSHAKE = 1, MLV_RUNNING = 2 };

/* What a call did: a combination of these. */
enum mlv_flags {
    MLV_TX = 1u << 0,          /* d->tx holds a frame to send */
    MLV_TICK = 1u << 1,        /* a tick began: sample now (mlv_device_sample) */
    MLV_CLOCK_START = 1u << 2, /* the handshake ended: restart the tick timer now */
    MLV_APPLIED = 1u << 3,     /* a COMMAND for the current tick was taken */
    MLV_LATE = 1u << 4,        /* a COMMAND for a tick that has passed: dropped */
    MLV_REFUSED = 1u << 5,     /* a COMMAND of the wrong coil count, a code out of range or a tick not yet sampled */
    MLV_STARTED = 1u << 6,
    MLV_STOPPED = 1u << 7,
    MLV_TRIPPED = 1u << 8      /* the watchdog switched the outputs off at the tick that ended */
};

/* The board's configuration (what INFO reports, and the timing constants in ticks). */
typedef struct {
    mlv_info info;
    uint8_t actuation;                 /* enum mlv_actuation */
    uint32_t watchdog_ticks;           /* >= 1 */
    uint32_t startup_ticks;            /* >= watchdog_ticks */
    uint32_t arm_commands;
    uint32_t handshake_ticks;          /* >= 1 */
    uint32_t resend_periods;           /* >= 1 */
    uint32_t handshake_watchdog_periods;   /* >= 1: the handshake's allowance between answers */
    uint16_t initial_codes[MLV_MAX_COILS];   /* the outputs from reset to the first command */
} mlv_device_config;

typedef struct {
    uint32_t samples_sent;       /* SAMPLES frames, the handshake's repeats included */
    uint32_t commands_taken;     /* in time */
    uint32_t commands_late;
    uint32_t commands_refused;
    uint32_t missed_deadlines;   /* ticks, while streaming, whose command did not come in time */
} mlv_device_counts;

typedef struct {
    mlv_device_config config;
    uint8_t mode;                /* enum mlv_mode */
    uint8_t streaming;
    uint8_t sampled;             /* the current tick's sample is taken */
    uint8_t answered;            /* the current tick's command came in time */
    uint8_t has_pending;         /* next_tick: a command waits for the next tick */
    uint8_t last_missed;         /* the tick that ended had no command in time */
    uint8_t tripped;             /* the watchdog holds the outputs off (until STOP) */
    uint32_t tick;
    uint32_t tripped_tick;
    uint32_t since_command;      /* ticks in a row without a command in time */
    uint32_t in_time;            /* commands in time since START (arming the watchdog) */
    uint32_t periods_waiting;    /* handshake: periods since its sample went out */
    uint32_t periods_unanswered; /* handshake: periods since the latest answer */
    uint32_t last_command_tick;  /* of the latest COMMAND of the right length */
    uint16_t seq;
    uint16_t outputs[MLV_MAX_COILS];
    uint16_t pending[MLV_MAX_COILS];
    uint8_t sample_payload[MLV_MAX_PAYLOAD];
    uint8_t sample_length;
    mlv_device_counts counts;
    uint8_t tx[MLV_MAX_FRAME];
    uint16_t tx_length;
} mlv_device;

/* Checks config and resets the device to it: 0, or -1 if a count or constant is out of range
 * (channels 1..MLV_MAX_CHANNELS, coils 1..MLV_MAX_COILS, bits 1..16, the tick counts above). */
int mlv_device_init(mlv_device *d, const mlv_device_config *config);

unsigned mlv_device_on_frame(mlv_device *d, const mlv_frame *frame);
unsigned mlv_device_on_period(mlv_device *d);

/* The A/D codes (config.info.channels of them) of the tick that began: SAMPLES goes out
 * (MLV_TX) while streaming. */
unsigned mlv_device_sample(mlv_device *d, const int16_t *codes);

#endif
