/* The STM32F405/F407 hardware layer (hal.h).  Register names: registers.h (RM0090). */
#include "hal.h"

#include "board.h"
#include "registers.h"

hal_status hal_state;

/* ---- bounded waits ---------------------------------------------------------------------------- */

/* Polls of a ready flag before giving up.  A poll is a peripheral read and a branch, >= ~6 cycles:
 * 200000 polls last >= 75 ms at the reset clock (16 MHz HSI), beyond the crystal's start-up (a few
 * ms) and the PLL's lock (< 1 ms). */
#define CLOCK_POLLS 200000u
/* A conversion at ADCCLK 21 MHz, 56 + 12 cycles, takes 3.2 us: its end (EOC) is waited for at most
 * 10 us, timed by SysTick (below).  QEMU's ADC model never sets EOC (its DR returns a value as soon
 * as SWSTART is set), so in the emulator (HAL_CLOCK_EMULATED) the wait is skipped: it would time out
 * every time, 80 us a tick, a fifth of a host core at 1 kHz. */
#define ADC_EOC_TIMEOUT_CYCLES (BOARD_SYSCLK_HZ / 100000u)
_Static_assert(BOARD_SYSCLK_HZ / 100000u <= BOARD_SYSCLK_HZ / MLV_RATE_HZ, "the bound is within a period");

/* 1 once (*reg & mask) == value, 0 if it is not within polls reads. */
static int wait_for(volatile uint32_t *reg, uint32_t mask, uint32_t value, uint32_t polls)
{
    for (uint32_t i = 0; i < polls; ++i)
        if ((*reg & mask) == value)
            return 1;
    return 0;
}

static void spin(uint32_t loops)
{
    for (volatile uint32_t i = 0; i < loops; ++i) {
    }
}

/* ---- the clock -------------------------------------------------------------------------------- */

/* The PLL: VCO input 2 MHz where the source allows it (RM0090's advice against jitter), else
 * 1 MHz; VCO 336 MHz; SYSCLK = VCO / 2 = 168 MHz; the 48 MHz clock = VCO / 7. */
#define PLL_INPUT_HZ(source) ((source) % 2000000u == 0u ? 2000000u : 1000000u)
#define PLL_M(source) ((source) / PLL_INPUT_HZ(source))
#define PLL_N(source) (336000000u / PLL_INPUT_HZ(source))
#define PLL_CFG(source) ((PLL_M(source) << RCC_PLLCFGR_PLLM_SHIFT) | (PLL_N(source) << RCC_PLLCFGR_PLLN_SHIFT) \
                         | (0u << RCC_PLLCFGR_PLLP_SHIFT) | (7u << RCC_PLLCFGR_PLLQ_SHIFT))
#define HSI_HZ 16000000u
_Static_assert(PLL_M(MLV_HSE_HZ) >= 2u && PLL_M(MLV_HSE_HZ) <= 63u, "HSE_HZ gives no valid PLLM");

static void clock_init(void)
{
    /* QEMU (7.2, -M netduinoplus2) models no RCC: the block is an unimplemented device whose
     * registers read 0.  On silicon RCC_CR can never read 0: the clock the core runs on has its
     * ready flag set (HSIRDY from reset, HSERDY or PLLRDY if a boot loader switched).  So
     * RCC_CR == 0 is the emulator, whose SYSCLK is fixed at 168 MHz: nothing to program, and no
     * wait below could end. */
    if (RCC_CR == 0u) {
        hal_state.clock = HAL_CLOCK_EMULATED;
        hal_state.sysclk_hz = BOARD_SYSCLK_HZ;
        hal_state.pclk1_hz = BOARD_SYSCLK_HZ / 4u;
        hal_state.pclk2_hz = BOARD_SYSCLK_HZ / 2u;
        return;
    }
    /* Back to the HSI with the PLL off, whatever a boot loader left: the PLL can only be set up
     * while it is off. */
    RCC_CR |= RCC_CR_HSION;
    (void)wait_for(&RCC_CR, RCC_CR_HSIRDY, RCC_CR_HSIRDY, CLOCK_POLLS);
    RCC_CFGR &= ~RCC_CFGR_SW_MASK;
    (void)wait_for(&RCC_CFGR, RCC_CFGR_SWS_MASK, 0u, CLOCK_POLLS);
    RCC_CR &= ~RCC_CR_PLLON;
    (void)wait_for(&RCC_CR, RCC_CR_PLLRDY, 0u, CLOCK_POLLS);

    /* Regulator scale 1 and 5 flash wait states (with the caches and the prefetch) before the
     * clock goes up to 168 MHz. */
    RCC_APB1ENR |= RCC_APB1ENR_PWREN;
    (void)RCC_APB1ENR;
    PWR_CR |= PWR_CR_VOS;
    FLASH_ACR = FLASH_ACR_LATENCY_5WS | FLASH_ACR_PRFTEN | FLASH_ACR_ICEN | FLASH_ACR_DCEN;
    (void)wait_for(&FLASH_ACR, FLASH_ACR_LATENCY_MASK, FLASH_ACR_LATENCY_5WS, CLOCK_POLLS);

    /* The crystal, or the HSI if it does not start. */
    uint32_t pll;
    RCC_CR |= RCC_CR_HSEON;
    if (wait_for(&RCC_CR, RCC_CR_HSERDY, RCC_CR_HSERDY, CLOCK_POLLS)) {
        pll = PLL_CFG(MLV_HSE_HZ) | RCC_PLLCFGR_PLLSRC_HSE;
        hal_state.clock = HAL_CLOCK_PLL_HSE;
    } else {
        RCC_CR &= ~RCC_CR_HSEON;
        pll = PLL_CFG(HSI_HZ);
        hal_state.clock = HAL_CLOCK_PLL_HSI;
    }
    RCC_PLLCFGR = (RCC_PLLCFGR & ~RCC_PLLCFGR_FIELDS) | pll;   /* reserved bits kept at reset */
    RCC_CR |= RCC_CR_PLLON;
    if (wait_for(&RCC_CR, RCC_CR_PLLRDY, RCC_CR_PLLRDY, CLOCK_POLLS)) {
        /* AHB 168 MHz, APB1 42 MHz (its timers 84 MHz), APB2 84 MHz. */
        RCC_CFGR = (RCC_CFGR & ~RCC_CFGR_PRESCALERS_MASK) | RCC_CFGR_HPRE_DIV1 | RCC_CFGR_PPRE1_DIV4
                   | RCC_CFGR_PPRE2_DIV2;
        RCC_CFGR = (RCC_CFGR & ~RCC_CFGR_SW_MASK) | RCC_CFGR_SW_PLL;
        if (wait_for(&RCC_CFGR, RCC_CFGR_SWS_MASK, RCC_CFGR_SWS_PLL, CLOCK_POLLS)) {
            hal_state.sysclk_hz = BOARD_SYSCLK_HZ;
            hal_state.pclk1_hz = BOARD_SYSCLK_HZ / 4u;
            hal_state.pclk2_hz = BOARD_SYSCLK_HZ / 2u;
            return;
        }
    }
    /* No PLL: stay on the 16 MHz HSI, every bus undivided. */
    RCC_CFGR &= ~(RCC_CFGR_SW_MASK | RCC_CFGR_PRESCALERS_MASK);
    RCC_CR &= ~RCC_CR_PLLON;
    hal_state.clock = HAL_CLOCK_HSI;
    hal_state.sysclk_hz = hal_state.pclk1_hz = hal_state.pclk2_hz = HSI_HZ;
}

/* ---- pins ------------------------------------------------------------------------------------- */

static void set_mode(uint32_t base, unsigned pin, uint32_t mode)
{
    GPIO_MODER(base) = (GPIO_MODER(base) & ~(3u << (2u * pin))) | (mode << (2u * pin));
}

static void set_af(uint32_t base, unsigned pin, uint32_t af)
{
    if (pin < 8u)
        GPIO_AFRL(base) = (GPIO_AFRL(base) & ~(0xFu << (4u * pin))) | (af << (4u * pin));
    else
        GPIO_AFRH(base) = (GPIO_AFRH(base) & ~(0xFu << (4u * (pin - 8u)))) | (af << (4u * (pin - 8u)));
}

#define PWM_FIRST_PIN 6u   /* PB6..PB9: TIM4 CH1..CH4 (AF2) */
#define AF_TIM4 2u
#define AF_USART1 7u

/* The coil pins driven low (push-pull outputs), as early as possible and from a fault. */
static void coil_pins_low(void)
{
    for (unsigned i = 0; i < BOARD_COILS; ++i) {
        GPIO_BSRR(GPIOB_BASE) = 1u << (16u + PWM_FIRST_PIN + i);
        set_mode(GPIOB_BASE, PWM_FIRST_PIN + i, GPIO_MODE_OUTPUT);
    }
}

static void pins_init(void)
{
    RCC_AHB1ENR |= RCC_AHB1ENR_GPIOAEN | RCC_AHB1ENR_GPIOBEN;
    (void)RCC_AHB1ENR;                  /* two cycles before the first access (RM0090 7.3) */
    coil_pins_low();
    for (unsigned pin = 0; pin < BOARD_CHANNELS; ++pin)
        set_mode(GPIOA_BASE, pin, GPIO_MODE_ANALOG);
    /* PA9 TX, PA10 RX (pulled up: the idle line level when nothing is connected). */
    set_af(GPIOA_BASE, 9u, AF_USART1);
    set_af(GPIOA_BASE, 10u, AF_USART1);
    GPIO_OSPEEDR(GPIOA_BASE) |= 2u << (2u * 9u);
    GPIO_PUPDR(GPIOA_BASE) = (GPIO_PUPDR(GPIOA_BASE) & ~(3u << (2u * 10u))) | (1u << (2u * 10u));
    set_mode(GPIOA_BASE, 9u, GPIO_MODE_AF);
    set_mode(GPIOA_BASE, 10u, GPIO_MODE_AF);
}

/* ---- the link: USART1 ------------------------------------------------------------------------- */

#define RX_RING 1024u      /* bytes, a power of two */
#define TX_RING 2048u
static volatile uint8_t rx_ring[RX_RING];
static volatile uint32_t rx_head, rx_tail;   /* written by the interrupt / by the main loop */
static volatile uint8_t tx_ring[TX_RING];
static volatile uint32_t tx_head, tx_tail;   /* both by the main loop (hal_tx_pump) */

static void usart_init(void)
{
    RCC_APB2ENR |= RCC_APB2ENR_USART1EN;
    (void)RCC_APB2ENR;
    /* Oversampling by 16: BRR = f_PCLK2 / baud (mantissa and 4-bit fraction), at least 1.0. */
    uint32_t brr = (hal_state.pclk2_hz + MLV_BAUD / 2u) / MLV_BAUD;
    USART1_BRR = brr < 16u ? 16u : brr;
    USART1_CR2 = 0u;                    /* 1 stop bit */
    USART1_CR3 = 0u;
    USART1_CR1 = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE | USART_CR1_RXNEIE;
    NVIC_IPR_BYTE(USART1_IRQN) = 0x40u;
    NVIC_ISER(USART1_IRQN / 32u) = 1u << (USART1_IRQN % 32u);
}

void hal_usart1_isr(void)
{
    uint32_t sr = USART1_SR;
    if (sr & (USART_SR_RXNE | USART_SR_ORE | USART_SR_FE | USART_SR_NF)) {
        uint8_t byte = (uint8_t)USART1_DR;  /* reading SR then DR clears the error flags too */
        if (sr & (USART_SR_ORE | USART_SR_FE | USART_SR_NF))
            ++hal_state.rx_errors;
        if (sr & USART_SR_RXNE) {
            uint32_t head = rx_head;
            if (head - rx_tail < RX_RING) {
                rx_ring[head % RX_RING] = byte;
                rx_head = head + 1u;
            } else {
                ++hal_state.rx_dropped;
            }
        }
    }
}

size_t hal_rx_read(uint8_t *out, size_t n)
{
    uint32_t tail = rx_tail, head = rx_head;
    size_t count = 0;
    while (tail != head && count < n)
        out[count++] = rx_ring[tail++ % RX_RING];
    rx_tail = tail;
    return count;
}

void hal_tx(const uint8_t *data, size_t n)
{
    uint32_t head = tx_head;
    if (TX_RING - (head - tx_tail) < n) {
        ++hal_state.tx_dropped;
        return;
    }
    for (size_t i = 0; i < n; ++i)
        tx_ring[head++ % TX_RING] = data[i];
    tx_head = head;
    hal_tx_pump();
}

int hal_tx_pump(void)
{
    uint32_t tail = tx_tail;
    while (tail != tx_head && (USART1_SR & USART_SR_TXE))
        USART1_DR = tx_ring[tail++ % TX_RING];
    tx_tail = tail;
    return tail != tx_head;
}

/* ---- the tick timer: SysTick ------------------------------------------------------------------ */

static volatile uint32_t periods;

void hal_systick_isr(void)
{
    periods = periods + 1u;
}

uint32_t hal_periods(void)
{
    return periods;
}

static void systick_start(void)
{
    SYST_RVR = hal_state.sysclk_hz / MLV_RATE_HZ - 1u;
    SYST_CVR = 0u;                      /* any write clears it: the count starts from the reload */
    SYST_CSR = SYST_CSR_CLKSOURCE | SYST_CSR_TICKINT | SYST_CSR_ENABLE;
}

uint32_t hal_tick_restart(void)
{
    SYST_CSR = 0u;
    SCB_ICSR = SCB_ICSR_PENDSTCLR;      /* a period that ended just now does not count */
    systick_start();
    return periods;
}

/* ---- the A/D: ADC1 ---------------------------------------------------------------------------- */

static void adc_init(void)
{
    RCC_APB2ENR |= RCC_APB2ENR_ADC1EN;
    (void)RCC_APB2ENR;
    ADC_CCR = (ADC_CCR & ~ADC_CCR_ADCPRE_MASK) | ADC_CCR_ADCPRE_DIV4;
    ADC1_CR1 = 0u;                      /* 12 bits, one channel, no interrupts */
    uint32_t smpr = 0u;
    for (unsigned ch = 0; ch < BOARD_CHANNELS; ++ch)
        smpr |= ADC_SMPR_56_CYCLES << (3u * ch);
    ADC1_SMPR2 = smpr;
    ADC1_SQR1 = 0u;                     /* a sequence of one conversion */
    ADC1_CR2 = ADC_CR2_ADON;
    spin(1000u);                        /* t_STAB (3 us) after ADON */
}

/* SYSCLK cycles since SysTick's count read start (it runs down from SYST_RVR to 0 and reloads;
 * right for spans shorter than a period). */
static uint32_t cycles_since(uint32_t start, uint32_t period)
{
    uint32_t now = SYST_CVR;
    return start >= now ? start - now : start + period - now;
}

void hal_adc_sample(uint16_t counts[8])
{
    uint32_t period = SYST_RVR + 1u;
    uint32_t bound = ADC_EOC_TIMEOUT_CYCLES * (hal_state.sysclk_hz / 1000000u) / (BOARD_SYSCLK_HZ / 1000000u);
    for (unsigned ch = 0; ch < BOARD_CHANNELS; ++ch) {
        ADC1_SQR3 = ch;
        ADC1_CR2 = ADC_CR2_ADON | ADC_CR2_SWSTART;
        uint32_t start = SYST_CVR;
        while (hal_state.clock != HAL_CLOCK_EMULATED && !(ADC1_SR & ADC_SR_EOC)) {
            if (cycles_since(start, period) > bound) {
                ++hal_state.adc_timeouts;
                break;
            }
        }
        counts[ch] = (uint16_t)(ADC1_DR & 0xFFFu);   /* reading DR clears EOC */
    }
}

/* ---- the D/A: TIM4's PWM ---------------------------------------------------------------------- */

static void pwm_init(void)
{
    RCC_APB1ENR |= RCC_APB1ENR_TIM4EN;
    (void)RCC_APB1ENR;
    TIM4_CR1 = 0u;
    TIM4_PSC = 0u;                      /* 84 MHz / 4096 = 20.5 kHz PWM (42 MHz APB1, timers x2) */
    TIM4_ARR = BOARD_PWM_TOP;
    for (unsigned i = 0; i < 4u; ++i)
        TIM4_CCR(i) = 0u;
    TIM4_CCMR1 = TIM_CCMR_PWM1_PRELOAD_BOTH;
    TIM4_CCMR2 = TIM_CCMR_PWM1_PRELOAD_BOTH;
    TIM4_CCER = TIM_CCER_CC1E | TIM_CCER_CC2E | TIM_CCER_CC3E | TIM_CCER_CC4E;
    TIM4_EGR = TIM_EGR_UG;              /* load the preloads (CCRs 0) */
    TIM4_CR1 = TIM_CR1_ARPE | TIM_CR1_CEN;
    for (unsigned i = 0; i < BOARD_COILS; ++i) {   /* only now from driven-low to the timer */
        set_af(GPIOB_BASE, PWM_FIRST_PIN + i, AF_TIM4);
        set_mode(GPIOB_BASE, PWM_FIRST_PIN + i, GPIO_MODE_AF);
    }
}

void hal_pwm_write(const uint16_t *codes, unsigned n)
{
    for (unsigned i = 0; i < n && i < 4u; ++i)
        TIM4_CCR(i) = codes[i] > BOARD_PWM_TOP ? BOARD_PWM_TOP : codes[i];
}

void hal_outputs_off(void)
{
    for (unsigned i = 0; i < 4u; ++i)
        TIM4_CCR(i) = 0u;
    coil_pins_low();
}

/* ---- together --------------------------------------------------------------------------------- */

void hal_init(void)
{
    clock_init();
    pins_init();
    pwm_init();
    adc_init();
    usart_init();
    SCB_SHPR3 = (SCB_SHPR3 & 0x00FFFFFFu) | (0x40u << 24);   /* SysTick as USART1: neither preempts */
    systick_start();
    __asm__ __volatile__("cpsie i" ::: "memory");
}

void hal_idle(uint32_t periods_seen)
{
    if (tx_tail != tx_head)
        return;                         /* still sending: the main loop pumps the bytes */
    /* With interrupts masked, so that none comes between the test and the sleep: WFI still wakes
     * on a pending one, taken once they are unmasked. */
    __asm__ __volatile__("cpsid i" ::: "memory");
    if (rx_head == rx_tail && periods == periods_seen)
        __asm__ __volatile__("wfi" ::: "memory");
    __asm__ __volatile__("cpsie i" ::: "memory");
}
