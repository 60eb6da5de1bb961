/*
 * The STM32F405/F407 hardware layer under the portable core (core/device.h): the clock, the link
 * (USART1), the tick timer (SysTick), the A/D (ADC1) and the D/A (TIM4's PWM).  Pins: board.h.
 *
 * Interrupts: USART1's receiver (its bytes into a ring buffer) and SysTick (one count per period).
 * Everything else runs in the main loop (main.c), the transmitter too: it moves the queued bytes
 * into USART1_DR whenever TXE is set (hal_tx_pump).  (No TXE interrupt: QEMU 7.2's USART model
 * raises its interrupt only for RXNE, so a TXE-driven transmitter would stall there.)
 */
#ifndef MAGLEV_STM32F4_HAL_H
#define MAGLEV_STM32F4_HAL_H

#include <stddef.h>
#include <stdint.h>

/* How the clock came up (hal_init). */
enum hal_clock {
    HAL_CLOCK_PLL_HSE = 0,   /* 168 MHz from the crystal (the normal case) */
    HAL_CLOCK_PLL_HSI = 1,   /* 168 MHz from the internal 16 MHz RC: the crystal did not start */
    HAL_CLOCK_HSI = 2,       /* 16 MHz: the PLL did not lock (ticks still at the rate; the link at
                              * most 1 Mbit/s, USART1_BRR clamped at 1.0) */
    HAL_CLOCK_EMULATED = 3   /* QEMU: no RCC to program (see hal.c), SYSCLK fixed at 168 MHz */
};

/* What the hardware layer saw: counters for a debugger (no frame carries them). */
typedef struct {
    uint8_t clock;               /* enum hal_clock */
    uint32_t sysclk_hz;          /* SYSCLK = HCLK, Hz */
    uint32_t pclk1_hz;           /* APB1 (TIM4's bus; its timers run at twice this when divided) */
    uint32_t pclk2_hz;           /* APB2 (USART1, ADC1) */
    uint32_t rx_dropped;         /* received bytes lost: the ring buffer was full */
    uint32_t rx_errors;          /* overrun, framing and noise flags seen */
    uint32_t tx_dropped;         /* frames not sent: the transmit buffer stayed full */
    uint32_t adc_timeouts;       /* conversions whose end (EOC) did not come within the bound */
} hal_status;

extern hal_status hal_state;

/* Clock, pins, USART1, ADC1, TIM4 (outputs at 0) and SysTick at MLV_RATE_HZ; interrupts on. */
void hal_init(void);

/* Periods of the tick timer elapsed since hal_init (wraps at 2^32): SysTick's interrupt counts. */
uint32_t hal_periods(void);

/* Restarts the tick timer now (MLV_CLOCK_START): its next period ends one period from now.
 * Returns hal_periods() after the restart, from which to count the periods that follow. */
uint32_t hal_tick_restart(void);

/* Up to n received bytes into out; returns how many (0: none waiting). */
size_t hal_rx_read(uint8_t *out, size_t n);

/* Queues n bytes (a frame) for transmission and starts sending them (hal_tx_pump); a frame that
 * does not fit in the transmit buffer (2048 bytes, ~10 ms of the link at 2 Mbit/s) is dropped and
 * counted rather than waited for: the tick loop never blocks on the link. */
void hal_tx(const uint8_t *data, size_t n);

/* Moves queued bytes into USART1 while its data register is empty (TXE); 1 if some are left. */
int hal_tx_pump(void);

/* One single conversion of each of IN0..IN7 (PA0..PA7), in order: counts 0..4095. */
void hal_adc_sample(uint16_t counts[8]);

/* The D/A codes (0..BOARD_PWM_TOP) of coils 1..n (n <= 4) into TIM4's CCR1..CCRn: each takes
 * effect at the end of the PWM period in progress (the compare preload, <= 49 us at 168 MHz). */
void hal_pwm_write(const uint16_t *codes, unsigned n);

/* Sleeps (WFI) until an interrupt, unless a byte is received or still to send, or a period is
 * waiting (periods_seen: the main loop's count of the periods it handled). */
void hal_idle(uint32_t periods_seen);

/* The interrupt handlers (startup.c's vector table). */
void hal_systick_isr(void);
void hal_usart1_isr(void);

/* All PWM outputs to 0 and the pins driven low: from a fault handler or a failed start-up. */
void hal_outputs_off(void);

#endif
