/*
 * Start-up of the STM32F405/F407 image: the vector table (at the start of flash, 0x08000000,
 * aliased at 0 after reset), the reset handler (FPU on, .data copied from flash, .bss zeroed,
 * main) and the default handler of every other exception and interrupt (outputs off, then halt).
 * Symbols from stm32f405.ld: _estack, _sidata, _sdata, _edata, _sbss, _ebss.
 */
#include <stdint.h>

#include "hal.h"
#include "registers.h"

extern uint32_t _estack;
extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss;

int main(void);
void reset_handler(void);
void default_handler(void);

typedef void (*vector)(void);

/* The Cortex-M4's 16 system vectors (the initial stack pointer first) and the STM32F405/F407's 82
 * interrupts (RM0090 table 61: WWDG = IRQ 0 .. FPU = IRQ 81). */
#define IRQS 82u
struct vector_table {
    uint32_t *initial_sp;
    vector system[15];                  /* reset, NMI, HardFault, ..., PendSV, SysTick */
    vector irq[IRQS];
};

#define D default_handler
#define D8 D, D, D, D, D, D, D, D

__attribute__((section(".isr_vector"), used)) const struct vector_table vector_table = {
    &_estack,
    {reset_handler, D, D, D, D, D, 0, 0, 0, 0, D, D, 0, D, hal_systick_isr},
    {
        D8, D8, D8, D8,                 /* IRQ 0..31 */
        D, D, D, D, D,                  /* IRQ 32..36 */
        hal_usart1_isr,                 /* IRQ 37: USART1 */
        D, D,                           /* IRQ 38, 39 */
        D8, D8, D8, D8, D8,             /* IRQ 40..79 */
        D, D,                           /* IRQ 80, 81 */
    },
};

void reset_handler(void)
{
    /* The FPU first (the image is built for -mfloat-abi=hard): CP10 and CP11 full access. */
    SCB_CPACR |= SCB_CPACR_CP10_CP11_FULL;
    __asm__ __volatile__("dsb\n\tisb" ::: "memory");
    SCB_VTOR = (uint32_t)(uintptr_t)&vector_table;

    const uint32_t *from = &_sidata;
    for (uint32_t *to = &_sdata; to < &_edata;)
        *to++ = *from++;
    for (uint32_t *to = &_sbss; to < &_ebss;)
        *to++ = 0u;

    (void)main();
    hal_outputs_off();
    for (;;) {
    }
}

/* A fault or an interrupt nobody enabled: the coils off at once (the PWM compare values to 0, the
 * pins driven low), then halt; the host's driver sees the samples stop and lands. */
void default_handler(void)
{
    __asm__ __volatile__("cpsid i" ::: "memory");
    hal_outputs_off();
    for (;;) {
    }
}
