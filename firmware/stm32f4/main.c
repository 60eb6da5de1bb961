/*
 * The DAQ's main loop on the STM32F405/F407: the portable core (core/device.h) driven as its header
 * says.
 *
 *   - every elapsed period of the tick timer (SysTick, counted by its interrupt) goes to
 *     mlv_device_on_period, first: the latch of a tick is on its timer edge;
 *   - the received bytes (USART1's ring buffer) go into an mlv_decoder, every frame to
 *     mlv_device_on_frame;
 *   - after every call: MLV_TX queues d->tx (the loop moves it into USART1 as it empties),
 *     d->outputs goes to TIM4's CCR1..4, MLV_CLOCK_START restarts the tick timer, and MLV_TICK
 *     samples IN0..IN7 (after the outputs are written: the latch first, then the sample) into
 *     mlv_device_sample, whose frame goes out in turn;
 *   - the A/D counts 0..4095 travel as the protocol's signed codes, count - 2048.
 *
 * No heap: the device, the decoder and the frame are static.
 */
#include <stddef.h>
#include <stdint.h>

#include "board.h"
#include "device.h"
#include "hal.h"
#include "protocol.h"

static mlv_device device;
static mlv_decoder decoder;
static mlv_frame frame;
static uint32_t periods_done;   /* the periods handed to mlv_device_on_period (hal_periods()'s count) */

static const mlv_device_config config = {
    .info = {
        .version = MLV_VERSION,
        .channels = BOARD_CHANNELS,
        .coils = BOARD_COILS,
        .adc_bits = BOARD_ADC_BITS,
        .dac_bits = BOARD_DAC_BITS,
        .rate_mhz = MLV_RATE_HZ * 1000u,
        .adc_low_mv = BOARD_ADC_LOW_MV,
        .adc_high_mv = BOARD_ADC_HIGH_MV,
        .dac_low_mv = BOARD_DAC_LOW_MV,
        .dac_high_mv = BOARD_DAC_HIGH_MV,
    },
    .actuation = MLV_NEXT_TICK,
    .watchdog_ticks = BOARD_WATCHDOG_TICKS,
    .startup_ticks = BOARD_STARTUP_TICKS,
    .arm_commands = BOARD_ARM_COMMANDS,
    .handshake_ticks = BOARD_HANDSHAKE_TICKS,
    .resend_periods = BOARD_RESEND_PERIODS,
    .handshake_watchdog_periods = BOARD_HANDSHAKE_WATCHDOG_PERIODS,
    .initial_codes = {0},                /* coils off from reset to the first command */
};

_Static_assert(BOARD_CHANNELS == 8u, "hal_adc_sample converts IN0..IN7");
_Static_assert(BOARD_COILS <= 4u, "TIM4 has four channels");
_Static_assert((1u << BOARD_DAC_BITS) - 1u == BOARD_PWM_TOP, "a D/A code is a compare value");

/* What a call's flags ask for (device.h); the sample's own call is acted on the same way. */
static void act(unsigned flags)
{
    if (flags & MLV_TX)
        hal_tx(device.tx, device.tx_length);
    hal_pwm_write(device.outputs, BOARD_COILS);
    if (flags & MLV_CLOCK_START)
        periods_done = hal_tick_restart();
    if (flags & MLV_TICK) {
        uint16_t counts[BOARD_CHANNELS];
        int16_t codes[BOARD_CHANNELS];
        hal_adc_sample(counts);
        for (unsigned i = 0; i < BOARD_CHANNELS; ++i)
            codes[i] = (int16_t)((int32_t)counts[i] - BOARD_ADC_OFFSET);
        unsigned sampled = mlv_device_sample(&device, codes);
        if (sampled & MLV_TX)
            hal_tx(device.tx, device.tx_length);
        hal_pwm_write(device.outputs, BOARD_COILS);
    }
}

static int service_periods(void)
{
    int any = 0;
    while (periods_done != hal_periods()) {
        ++periods_done;
        act(mlv_device_on_period(&device));
        any = 1;
    }
    return any;
}

int main(void)
{
    hal_init();
    if (mlv_device_init(&device, &config) != 0) {   /* board.h out of the core's ranges */
        hal_outputs_off();
        for (;;) {
        }
    }
    mlv_decoder_init(&decoder);
    hal_pwm_write(device.outputs, BOARD_COILS);
    periods_done = hal_periods();
    for (;;) {
        int busy = service_periods();
        uint8_t bytes[64];
        size_t n = hal_rx_read(bytes, sizeof bytes);
        if (n) {
            /* All n fit: mlv_decoder_next returned 0 since the last write and n <= 250. */
            (void)mlv_decoder_write(&decoder, bytes, n);
            while (mlv_decoder_next(&decoder, &frame)) {
                act(mlv_device_on_frame(&device, &frame));
                (void)service_periods();
            }
            busy = 1;
        }
        if (hal_tx_pump())
            busy = 1;
        if (!busy)
            hal_idle(periods_done);
    }
}
