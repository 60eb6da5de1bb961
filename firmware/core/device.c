/* The DAQ's device logic (device.h). */
#include "device.h"

#include <string.h>

static unsigned transmit(mlv_device *d, uint8_t kind, const uint8_t *payload, size_t n)
{
    d->tx_length = (uint16_t)mlv_encode(kind, d->seq++, payload, n, d->tx);
    return MLV_TX;
}

static void outputs_off(mlv_device *d)
{
    memset(d->outputs, 0, sizeof d->outputs);
}

int mlv_device_init(mlv_device *d, const mlv_device_config *config)
{
    const mlv_info *info = &config->info;
    if (info->channels < 1 || info->channels > MLV_MAX_CHANNELS || info->coils < 1 || info->coils > MLV_MAX_COILS
        || info->adc_bits < 1 || info->adc_bits > 16 || info->dac_bits < 1 || info->dac_bits > 16
        || info->rate_mhz == 0 || config->actuation > MLV_ON_ARRIVAL || config->watchdog_ticks < 1
        || config->startup_ticks < config->watchdog_ticks || config->handshake_ticks < 1
        || config->resend_periods < 1 || config->handshake_watchdog_periods < 1)
        return -1;
    uint32_t top = (1u << info->dac_bits) - 1u;
    for (unsigned i = 0; i < info->coils; ++i)
        if (config->initial_codes[i] > top)
            return -1;
    memset(d, 0, sizeof *d);
    d->config = *config;
    memcpy(d->outputs, config->initial_codes, sizeof d->outputs);
    return 0;
}

/* To the next tick: latch (next_tick) the command that came in time for the tick that ends, or
 * count its missed deadline and run the watchdog. */
static unsigned advance(mlv_device *d)
{
    unsigned flags = 0;
    if (d->answered) {
        d->last_missed = 0;
        if (d->config.actuation == MLV_NEXT_TICK && d->has_pending)
            memcpy(d->outputs, d->pending, sizeof d->outputs);
    } else {
        d->last_missed = 1;
        if (d->streaming) {
            ++d->counts.missed_deadlines;
            ++d->since_command;
            uint32_t limit = d->in_time >= d->config.arm_commands ? d->config.watchdog_ticks
                                                                  : d->config.startup_ticks;
            if (d->since_command >= limit && !d->tripped) {
                d->tripped = 1;
                d->tripped_tick = d->tick;
                outputs_off(d);
                flags |= MLV_TRIPPED;
            }
        }
    }
    d->answered = d->has_pending = d->sampled = 0;
    ++d->tick;
    return flags | MLV_TICK;
}

static void reset_watchdog(mlv_device *d)
{
    d->since_command = d->in_time = 0;
    d->tripped = 0;
}

static unsigned on_command(mlv_device *d, const mlv_frame *frame)
{
    uint32_t tick;
    uint16_t codes[MLV_MAX_COILS];
    unsigned coils = d->config.info.coils;
    if (mlv_parse_command(frame->payload, frame->length, coils, &tick, codes) != 0) {
        ++d->counts.commands_refused;
        return MLV_REFUSED;
    }
    d->last_command_tick = tick;
    uint32_t top = (1u << d->config.info.dac_bits) - 1u;
    for (unsigned i = 0; i < coils; ++i) {
        if (codes[i] > top) {
            ++d->counts.commands_refused;
            return MLV_REFUSED;
        }
    }
    if (tick < d->tick) {
        ++d->counts.commands_late;
        return MLV_LATE;
    }
    if (tick > d->tick || !d->sampled || d->answered) {
        ++d->counts.commands_refused;
        return MLV_REFUSED;
    }
    if (d->tripped)
        memset(codes, 0, sizeof codes);
    d->answered = 1;
    d->since_command = 0;
    ++d->in_time;
    ++d->counts.commands_taken;
    if (d->config.actuation == MLV_NEXT_TICK) {
        memcpy(d->pending, codes, sizeof d->pending);
        d->has_pending = 1;
    } else {
        memcpy(d->outputs, codes, sizeof d->outputs);
    }
    if (d->mode != MLV_HANDSHAKE)
        return MLV_APPLIED;
    if (tick + 1 >= d->config.handshake_ticks) {
        d->mode = MLV_RUNNING;
        return MLV_APPLIED | MLV_CLOCK_START;
    }
    d->periods_waiting = d->periods_unanswered = 0;
    return MLV_APPLIED | advance(d);
}

unsigned mlv_device_on_frame(mlv_device *d, const mlv_frame *frame)
{
    uint8_t info[MLV_INFO_BYTES];
    switch (frame->kind) {
    case MLV_HELLO:
        return transmit(d, MLV_INFO, info, mlv_info_payload(&d->config.info, info));
    case MLV_START:
        if (d->streaming)
            return 0;
        d->streaming = 1;
        reset_watchdog(d);
        if (d->mode != MLV_IDLE)
            return MLV_STARTED;
        d->mode = MLV_HANDSHAKE;           /* tick 0, from the rest state */
        d->periods_waiting = 0;
        return MLV_STARTED | MLV_TICK;
    case MLV_STOP:
        if (!d->streaming)
            return 0;
        d->streaming = 0;
        d->has_pending = 0;
        outputs_off(d);
        return MLV_STOPPED;
    case MLV_COMMAND:
        return d->streaming ? on_command(d, frame) : 0;
    default:
        return 0;
    }
}

unsigned mlv_device_on_period(mlv_device *d)
{
    switch (d->mode) {
    case MLV_RUNNING:
        return advance(d);
    case MLV_HANDSHAKE: {
        unsigned flags = 0;
        if (!d->streaming || !d->sampled)
            return 0;
        if (d->in_time && !d->tripped && ++d->periods_unanswered >= d->config.handshake_watchdog_periods) {
            d->tripped = 1;                /* a command's outputs, and the host gone quiet */
            d->tripped_tick = d->tick;
            outputs_off(d);
            flags |= MLV_TRIPPED;
        }
        if (++d->periods_waiting < d->config.resend_periods)
            return flags;
        d->periods_waiting = 0;
        ++d->counts.samples_sent;
        return flags | transmit(d, MLV_SAMPLES, d->sample_payload, d->sample_length);
    }
    default:
        return 0;
    }
}

unsigned mlv_device_sample(mlv_device *d, const int16_t *codes)
{
    d->sample_length = (uint8_t)mlv_samples_payload(d->tick, codes, d->config.info.channels, d->sample_payload);
    d->sampled = 1;
    if (!d->streaming)
        return 0;
    ++d->counts.samples_sent;
    return transmit(d, MLV_SAMPLES, d->sample_payload, d->sample_length);
}
