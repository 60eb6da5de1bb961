/*
 * The STM32F405/F407 registers this firmware uses, and only those: addresses and bit fields as
 * RM0090 (the STM32F405/415/407/417 reference manual) and PM0214 (the Cortex-M4 programming
 * manual) name them.  Written for this firmware; no vendor header is used.
 *
 * REG(address) is the 32-bit register at that address (every peripheral register here is accessed
 * as a word).
 */
#ifndef MAGLEV_STM32F4_REGISTERS_H
#define MAGLEV_STM32F4_REGISTERS_H

#include <stdint.h>

#define REG(address) (*(volatile uint32_t *)(uintptr_t)(address))

/* ---- RCC: reset and clock control (RM0090 section 7.3) ------------------------------------ */
#define RCC_BASE 0x40023800u
#define RCC_CR REG(RCC_BASE + 0x00u)
#define RCC_PLLCFGR REG(RCC_BASE + 0x04u)
#define RCC_CFGR REG(RCC_BASE + 0x08u)
#define RCC_AHB1ENR REG(RCC_BASE + 0x30u)
#define RCC_APB1ENR REG(RCC_BASE + 0x40u)
#define RCC_APB2ENR REG(RCC_BASE + 0x44u)

#define RCC_CR_HSION (1u << 0)
#define RCC_CR_HSIRDY (1u << 1)       /* set by hardware: the reset clock runs (always, on silicon) */
#define RCC_CR_HSEON (1u << 16)
#define RCC_CR_HSERDY (1u << 17)
#define RCC_CR_PLLON (1u << 24)
#define RCC_CR_PLLRDY (1u << 25)

#define RCC_PLLCFGR_PLLM_SHIFT 0u      /* 2..63: VCO input = source / PLLM (1..2 MHz) */
#define RCC_PLLCFGR_PLLN_SHIFT 6u      /* 50..432: VCO output = VCO input * PLLN (100..432 MHz) */
#define RCC_PLLCFGR_PLLP_SHIFT 16u     /* 0: /2, 1: /4, 2: /6, 3: /8 (SYSCLK <= 168 MHz) */
#define RCC_PLLCFGR_PLLSRC_HSE (1u << 22)
#define RCC_PLLCFGR_PLLQ_SHIFT 24u     /* 2..15: the 48 MHz clock (USB OTG FS, SDIO, RNG) */
#define RCC_PLLCFGR_FIELDS 0x0F437FFFu /* PLLM, PLLN, PLLP, PLLSRC, PLLQ: the rest is reserved */

#define RCC_CFGR_SW_MASK (3u << 0)
#define RCC_CFGR_SW_PLL (2u << 0)
#define RCC_CFGR_SWS_MASK (3u << 2)
#define RCC_CFGR_SWS_PLL (2u << 2)
#define RCC_CFGR_HPRE_DIV1 (0u << 4)   /* AHB = SYSCLK */
#define RCC_CFGR_PPRE1_DIV4 (5u << 10) /* APB1 = AHB / 4 (<= 42 MHz) */
#define RCC_CFGR_PPRE2_DIV2 (4u << 13) /* APB2 = AHB / 2 (<= 84 MHz) */
#define RCC_CFGR_PRESCALERS_MASK ((0xFu << 4) | (7u << 10) | (7u << 13))

#define RCC_AHB1ENR_GPIOAEN (1u << 0)
#define RCC_AHB1ENR_GPIOBEN (1u << 1)
#define RCC_APB1ENR_TIM4EN (1u << 2)
#define RCC_APB1ENR_PWREN (1u << 28)
#define RCC_APB2ENR_USART1EN (1u << 4)
#define RCC_APB2ENR_ADC1EN (1u << 8)

/* ---- PWR: power control (RM0090 section 5.4) ----------------------------------------------- */
#define PWR_BASE 0x40007000u
#define PWR_CR REG(PWR_BASE + 0x00u)
#define PWR_CR_VOS (1u << 14)          /* regulator scale 1: needed for 168 MHz */

/* ---- FLASH interface (RM0090 section 3.9) -------------------------------------------------- */
#define FLASH_BASE_R 0x40023C00u
#define FLASH_ACR REG(FLASH_BASE_R + 0x00u)
#define FLASH_ACR_LATENCY_MASK (7u << 0)
#define FLASH_ACR_LATENCY_5WS (5u << 0)  /* 150 < HCLK <= 168 MHz at 2.7..3.6 V (RM0090 table 10) */
#define FLASH_ACR_PRFTEN (1u << 8)
#define FLASH_ACR_ICEN (1u << 9)
#define FLASH_ACR_DCEN (1u << 10)

/* ---- GPIO (RM0090 section 8.4) -------------------------------------------------------------- */
#define GPIOA_BASE 0x40020000u
#define GPIOB_BASE 0x40020400u
#define GPIO_MODER(base) REG((base) + 0x00u)    /* 2 bits per pin: 0 input, 1 output, 2 AF, 3 analog */
#define GPIO_OSPEEDR(base) REG((base) + 0x08u)  /* 2 bits per pin: 0 low .. 3 very high */
#define GPIO_PUPDR(base) REG((base) + 0x0Cu)    /* 2 bits per pin: 0 none, 1 pull-up, 2 pull-down */
#define GPIO_BSRR(base) REG((base) + 0x18u)     /* low half sets, high half resets a pin */
#define GPIO_AFRL(base) REG((base) + 0x20u)     /* 4 bits per pin, pins 0..7 */
#define GPIO_AFRH(base) REG((base) + 0x24u)     /* 4 bits per pin, pins 8..15 */
#define GPIO_MODE_OUTPUT 1u
#define GPIO_MODE_AF 2u
#define GPIO_MODE_ANALOG 3u

/* ---- USART1 (RM0090 section 30.6) ----------------------------------------------------------- */
#define USART1_BASE 0x40011000u
#define USART1_SR REG(USART1_BASE + 0x00u)
#define USART1_DR REG(USART1_BASE + 0x04u)
#define USART1_BRR REG(USART1_BASE + 0x08u)
#define USART1_CR1 REG(USART1_BASE + 0x0Cu)
#define USART1_CR2 REG(USART1_BASE + 0x10u)
#define USART1_CR3 REG(USART1_BASE + 0x14u)
#define USART_SR_FE (1u << 1)
#define USART_SR_NF (1u << 2)
#define USART_SR_ORE (1u << 3)
#define USART_SR_RXNE (1u << 5)
#define USART_SR_TXE (1u << 7)
#define USART_CR1_RE (1u << 2)
#define USART_CR1_TE (1u << 3)
#define USART_CR1_RXNEIE (1u << 5)
#define USART_CR1_UE (1u << 13)
#define USART1_IRQN 37u

/* ---- ADC1 and the ADC common registers (RM0090 section 13.13) -------------------------------- */
#define ADC1_BASE 0x40012000u
#define ADC1_SR REG(ADC1_BASE + 0x00u)
#define ADC1_CR1 REG(ADC1_BASE + 0x04u)
#define ADC1_CR2 REG(ADC1_BASE + 0x08u)
#define ADC1_SMPR2 REG(ADC1_BASE + 0x10u)   /* 3 bits per channel 0..9: the sampling time */
#define ADC1_SQR1 REG(ADC1_BASE + 0x2Cu)    /* L (bits 20..23): conversions in the sequence - 1 */
#define ADC1_SQR3 REG(ADC1_BASE + 0x34u)    /* SQ1 (bits 0..4): the first channel converted */
#define ADC1_DR REG(ADC1_BASE + 0x4Cu)
#define ADC_CCR REG(0x40012300u + 0x04u)
#define ADC_SR_EOC (1u << 1)
#define ADC_CR2_ADON (1u << 0)
#define ADC_CR2_SWSTART (1u << 30)
#define ADC_CCR_ADCPRE_MASK (3u << 16)
#define ADC_CCR_ADCPRE_DIV4 (1u << 16)      /* ADCCLK = APB2 / 4 (21 MHz of 84 MHz; <= 36 MHz) */
#define ADC_SMPR_56_CYCLES 3u

/* ---- TIM4: a general-purpose timer (RM0090 section 18.4) ------------------------------------ */
#define TIM4_BASE 0x40000800u
#define TIM4_CR1 REG(TIM4_BASE + 0x00u)
#define TIM4_EGR REG(TIM4_BASE + 0x14u)
#define TIM4_CCMR1 REG(TIM4_BASE + 0x18u)
#define TIM4_CCMR2 REG(TIM4_BASE + 0x1Cu)
#define TIM4_CCER REG(TIM4_BASE + 0x20u)
#define TIM4_PSC REG(TIM4_BASE + 0x28u)
#define TIM4_ARR REG(TIM4_BASE + 0x2Cu)
#define TIM4_CCR(n) REG(TIM4_BASE + 0x34u + 4u * (n))   /* n = 0..3: CCR1..CCR4 */
#define TIM_CR1_CEN (1u << 0)
#define TIM_CR1_ARPE (1u << 7)
#define TIM_EGR_UG (1u << 0)
/* CCMRx: output compare mode 110 (PWM mode 1: high while CNT < CCR) with the preload (OCxPE) on,
 * for the two channels of the register (bits 3..6 and 11..14). */
#define TIM_CCMR_PWM1_PRELOAD_BOTH ((6u << 4) | (1u << 3) | (6u << 12) | (1u << 11))
#define TIM_CCER_CC1E (1u << 0)
#define TIM_CCER_CC2E (1u << 4)
#define TIM_CCER_CC3E (1u << 8)
#define TIM_CCER_CC4E (1u << 12)

/* ---- Cortex-M4 system registers (PM0214 chapter 4) ------------------------------------------ */
#define SYST_CSR REG(0xE000E010u)
#define SYST_RVR REG(0xE000E014u)            /* 24 bits */
#define SYST_CVR REG(0xE000E018u)
#define SYST_CSR_ENABLE (1u << 0)
#define SYST_CSR_TICKINT (1u << 1)
#define SYST_CSR_CLKSOURCE (1u << 2)         /* the processor clock (HCLK), not HCLK / 8 */

#define NVIC_ISER(n) REG(0xE000E100u + 4u * (n))
#define NVIC_IPR_BYTE(irq) (*(volatile uint8_t *)(uintptr_t)(0xE000E400u + (irq)))

#define SCB_ICSR REG(0xE000ED04u)
#define SCB_ICSR_PENDSTCLR (1u << 25)
#define SCB_VTOR REG(0xE000ED08u)
#define SCB_SHPR3 REG(0xE000ED20u)           /* bits 24..31: the SysTick's priority */
#define SCB_CPACR REG(0xE000ED88u)
#define SCB_CPACR_CP10_CP11_FULL (0xFu << 20)

#endif
