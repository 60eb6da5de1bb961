/*
 * The STM32F405/F407 DAQ board: what INFO reports and the device's timing constants.
 *
 * The make variables (make stm32 RATE_HZ=... BAUD=... HSE_HZ=...) come in as MLV_RATE_HZ,
 * MLV_BAUD and MLV_HSE_HZ; make WATCHDOG_MS=... (MLV_WATCHDOG_MS) lengthens the watchdog of an image
 * built for a test whose subject is not the watchdog (test/test_firmware_qemu.py): the default is the
 * emulator's and the board's, not to be changed.
 *
 * Pin map (hal.c):
 *   A/D   ADC1 IN0..IN7 on PA0..PA7: channel i of SAMPLES is INi.  The analog front end maps the
 *         connector's BOARD_ADC_LOW_MV..BOARD_ADC_HIGH_MV onto the pin's 0..3.3 V; the 12-bit count
 *         0..4095 travels as the protocol's signed code, count - 2048.
 *   D/A   TIM4 CH1..CH4 (PWM, ARR 4095) on PB6..PB9 for coils 1..4: the D/A code is the compare
 *         value CCRn, 0..4095 (duty code / 4096); the power stage's command input reads the
 *         filtered PWM as BOARD_DAC_LOW_MV..BOARD_DAC_HIGH_MV.
 *   Link  USART1, TX PA9 and RX PA10 (AF7), 8N1 at MLV_BAUD bit/s.
 */
#ifndef MAGLEV_STM32F4_BOARD_H
#define MAGLEV_STM32F4_BOARD_H

#include <stdint.h>

#ifndef MLV_RATE_HZ
#define MLV_RATE_HZ 1000u            /* the tick rate, Hz (make RATE_HZ) */
#endif
#ifndef MLV_BAUD
#define MLV_BAUD 2000000u            /* USART1's rate, bit/s (make BAUD) */
#endif
#ifndef MLV_HSE_HZ
#define MLV_HSE_HZ 8000000u          /* the board's crystal, Hz (make HSE_HZ: 8 or 25 MHz boards) */
#endif

#define BOARD_SYSCLK_HZ 168000000u   /* SYSCLK = HCLK from the PLL, Hz (QEMU's netduinoplus2 too) */

#define BOARD_CHANNELS 8u            /* A/D channels */
#define BOARD_COILS 4u               /* D/A channels (coils) */
#define BOARD_ADC_BITS 12u
#define BOARD_ADC_LOW_MV (-20000)    /* the A/D input range at the connector, mV (as the emulator's) */
#define BOARD_ADC_HIGH_MV 20000
#define BOARD_ADC_OFFSET 2048        /* 2^(bits - 1): count - offset is the protocol's signed code */
#define BOARD_DAC_BITS 12u
#define BOARD_PWM_TOP 4095u          /* TIM4 ARR: the largest D/A code */
#define BOARD_DAC_LOW_MV 0           /* the power stage's command range, mV (the vehicle's 0..5 V) */
#define BOARD_DAC_HIGH_MV 5000

/* The device's timing (docs/hardware.md), in ms, converted to ticks below. */
#ifndef MLV_WATCHDOG_MS
#define MLV_WATCHDOG_MS 30u          /* without a command in time: outputs off (latched to STOP) */
#endif
#define BOARD_WATCHDOG_MS MLV_WATCHDOG_MS
#define BOARD_STARTUP_MS 250u        /* the watchdog's allowance until BOARD_ARM_COMMANDS came */
#define BOARD_ARM_COMMANDS 25u
#define BOARD_HANDSHAKE_TICKS 10u
#define BOARD_RESEND_MS 100u         /* a handshake sample is sent again this often until answered */
#define BOARD_HANDSHAKE_WATCHDOG_MS 1000u   /* in the handshake, once a command is in force: the
                                               longest wait for the next answer before outputs off */

/* round(ms / 1000 * rate) as Python's round() does it (halves to even), for integer rates: the
 * constants are then those of the emulator (maglev_bringup.device.device), which computes
 * watchdog_ticks = max(1, round(0.03 * rate)) and startup_ticks = max(watchdog_ticks,
 * round(0.25 * rate)). */
#define BOARD_MS_PRODUCT(ms) ((unsigned long long)(ms) * (unsigned long long)(MLV_RATE_HZ))
#define BOARD_ROUND_HALF_EVEN(ms)                                                              \
    ((uint32_t)(BOARD_MS_PRODUCT(ms) / 1000u                                                   \
                + ((BOARD_MS_PRODUCT(ms) % 1000u > 500u                                        \
                    || (BOARD_MS_PRODUCT(ms) % 1000u == 500u && (BOARD_MS_PRODUCT(ms) / 1000u) % 2u == 1u)) \
                       ? 1u                                                                    \
                       : 0u)))
#define BOARD_AT_LEAST(value, low) ((value) > (low) ? (value) : (low))

#define BOARD_WATCHDOG_TICKS BOARD_AT_LEAST(BOARD_ROUND_HALF_EVEN(BOARD_WATCHDOG_MS), 1u)
#define BOARD_STARTUP_TICKS BOARD_AT_LEAST(BOARD_ROUND_HALF_EVEN(BOARD_STARTUP_MS), BOARD_WATCHDOG_TICKS)
#define BOARD_RESEND_PERIODS BOARD_AT_LEAST(BOARD_ROUND_HALF_EVEN(BOARD_RESEND_MS), 1u)
#define BOARD_HANDSHAKE_WATCHDOG_PERIODS BOARD_AT_LEAST(BOARD_ROUND_HALF_EVEN(BOARD_HANDSHAKE_WATCHDOG_MS), 1u)

/* SysTick counts SYSCLK: one period of the rate must be a whole number of cycles (so that INFO's
 * rate is the true one) and fit its 24-bit reload. */
_Static_assert(BOARD_SYSCLK_HZ % MLV_RATE_HZ == 0u, "RATE_HZ must divide 168 MHz");
_Static_assert(BOARD_SYSCLK_HZ / MLV_RATE_HZ - 1u <= 0x00FFFFFFu, "RATE_HZ too low for SysTick (>= 11 Hz)");
_Static_assert(MLV_RATE_HZ <= 100000u, "RATE_HZ above 100 kHz");
/* A SAMPLES frame (8 + 4 + 2 per channel bytes, 10 bits each on the line) every tick must fit the link. */
_Static_assert((8u + 4u + 2u * BOARD_CHANNELS) * 10u * (unsigned long long)MLV_RATE_HZ <= MLV_BAUD,
               "BAUD too low for RATE_HZ: the samples would not fit the link");
_Static_assert(MLV_HSE_HZ % 1000000u == 0u && MLV_HSE_HZ >= 4000000u && MLV_HSE_HZ <= 26000000u,
               "HSE_HZ must be a whole number of MHz in 4..26 MHz");

#endif
