/*
 * wt_icount.c - a QEMU TCG plugin that counts the guest instructions of
 * every call of chosen functions, callees included, with the instruction
 * mix and a Cortex-M4 cycle estimate.
 *
 *   qemu-system-arm ... -plugin build/arm/wt_icount.so,fn=0x1234:wt_model_step,skip=600 -d plugin
 *
 * fn=ADDR:NAME[:SKIP]  (up to 8) the function entered at ADDR (the Thumb
 *                bit is ignored); its first SKIP calls are left out;
 *                SKIP "@": its calls while the first fn= still skips (a
 *                function called on some ticks only, the output frames of
 *                a send schedule: left out over the same start-up ticks)
 * skip=N        the default SKIP (start-up ticks differ from the rest)
 * profile=FILE  at exit, write "vaddr count" for every instruction executed
 *                inside a measured call (skipped calls included), for a
 *                per-source-line profile (tools/arm/arm_bench.py --profile)
 *
 * A call starts when the function's first instruction executes; the return
 * address is the end of the instruction executed just before it (the BL or
 * BLX), and the call ends when execution reaches that address.  So callees,
 * libgcc helpers included, count towards their caller, and a tail call out
 * of the function still ends at the original return.  A function entered
 * by a plain branch (a tail call into it) has no known return: such entries
 * are only counted (untracked=).  Exceptions are not
 * told apart: the image measured (firmware/ports/mps2) takes none.
 *
 * Cycle estimate, Cortex-M4 TRM (ARM DDI 0439B) 3.3.1, zero-wait memory:
 * 1 per instruction, +1 per load (LDR, 2 cycles), LDRD/STRD 3, LDM/STM/
 * PUSH/POP 1 + registers, SDIV/UDIV 12 (the worst case), and a taken branch
 * 1 + 2 for the pipeline refill.  The STM32F4's flash wait states are left
 * out (its ART accelerator hides most of them on straight code): the figure
 * is a floor, the instruction count is exact.
 *
 * The report goes to QEMU's log (-d plugin): one line per function,
 *   icount NAME calls=C insns=I min=.. max=.. mean=.. cycles=.. loads=.. stores=.. mul=.. mull=.. div=.. branches=.. taken=..
 */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qemu_plugin_api.h"

WT_QEMU_PLUGIN_EXPORT int qemu_plugin_version = WT_QEMU_PLUGIN_API_VERSION;

#define MAX_FN 8
#define MAX_DEPTH 64
#define HASH_SIZE (1u << 16)

enum cls { C_ALU, C_LOAD, C_STORE, C_LDRD, C_MULTI, C_MUL, C_MULL, C_DIV, C_BRANCH, C_COUNT };

typedef struct {
    uint64_t vaddr;
    uint32_t size;
    uint8_t cls;
    uint8_t nregs;      /* LDM/STM/PUSH/POP */
    uint8_t writes_pc;  /* POP {..pc}: always a taken branch */
    uint8_t is_call;    /* BL, BLX */
    int8_t fn;          /* index of the function entered here, or -1 */
    uint64_t execs;     /* times executed while a measured call was open (profile=) */
} insn_t;

typedef struct {
    uint64_t insns, cycles, taken, n[C_COUNT];
} counters_t;

typedef struct {
    char name[64];
    uint64_t entry;
    uint64_t calls, skipped, skip, untracked;
    uint64_t min, max;
    counters_t sum;
} fn_t;

typedef struct {
    int fn;
    uint64_t ret;
    counters_t at_entry;
} frame_t;

static fn_t s_fn[MAX_FN];
static int s_nfn;
static uint64_t s_skip;
#define SKIP_WITH_FIRST (UINT64_MAX - 1u)   /* fn=ADDR:NAME:@ */
static const char *s_profile;   /* profile=FILE: "vaddr count" per instruction */
static insn_t *s_table[HASH_SIZE];
static counters_t s_now;
static const insn_t *s_prev;
static frame_t s_stack[MAX_DEPTH];
static int s_depth;

static int starts_with(const char *s, const char *p) { return strncmp(s, p, strlen(p)) == 0; }

static int is_branch(const char *m)
{
    static const char *const cond[] = { "eq", "ne", "cs", "hs", "cc", "lo", "mi", "pl", "vs", "vc",
                                        "hi", "ls", "ge", "lt", "gt", "le", "al" };
    size_t i;
    if (!strcmp(m, "b") || !strcmp(m, "bl") || !strcmp(m, "blx") || !strcmp(m, "bx") || !strcmp(m, "cbz")
        || !strcmp(m, "cbnz") || !strcmp(m, "tbb") || !strcmp(m, "tbh")) {
        return 1;
    }
    if (m[0] == 'b' && strlen(m) == 3) {
        for (i = 0; i < sizeof cond / sizeof cond[0]; i++) {
            if (!strcmp(m + 1, cond[i])) { return 1; }
        }
    }
    return 0;
}

static void classify(insn_t *in, const char *disas)
{
    char m[16] = { 0 };
    const char *p = disas;
    size_t n = 0;
    while (*p == ' ' || *p == '\t') { p++; }
    while (*p && *p != ' ' && *p != '\t' && *p != '.' && n < sizeof m - 1) { m[n++] = *p++; }
    in->cls = C_ALU;
    if (starts_with(m, "push") || starts_with(m, "pop") || starts_with(m, "ldm") || starts_with(m, "stm")) {
        const char *r = strchr(disas, '{');
        in->cls = C_MULTI;
        in->nregs = 0;
        if (r) {
            /* count registers in {r4, r5, lr} or {r4-r7, pc} */
            int last = -1;
            for (; *r && *r != '}'; r++) {
                if (*r == 'r' && r[1] >= '0' && r[1] <= '9') {
                    int reg = atoi(r + 1);
                    if (last >= 0) { in->nregs = (uint8_t)(in->nregs + (reg - last)); last = -1; }
                    else { in->nregs++; }
                } else if (*r == '-') {
                    const char *q = r - 1;
                    while (q > disas && *q >= '0' && *q <= '9') { q--; }
                    last = atoi(q + 1);
                } else if ((r[0] == 'l' && r[1] == 'r') || (r[0] == 'p' && r[1] == 'c') || (r[0] == 'i' && r[1] == 'p')
                           || (r[0] == 's' && r[1] == 'l') || (r[0] == 'f' && r[1] == 'p')) {
                    in->nregs++;
                    if (r[0] == 'p' && starts_with(m, "pop")) { in->writes_pc = 1; }
                    r++;
                }
            }
        }
    } else if (starts_with(m, "ldrd") || starts_with(m, "strd")) {
        in->cls = C_LDRD;
    } else if (starts_with(m, "ldr")) {
        in->cls = C_LOAD;
        if (strstr(disas, " pc,") || strstr(disas, "\tpc,")) { in->writes_pc = 1; }
    } else if (starts_with(m, "str")) {
        in->cls = C_STORE;
    } else if (starts_with(m, "smull") || starts_with(m, "umull") || starts_with(m, "smlal")
               || starts_with(m, "umlal") || starts_with(m, "umaal")) {
        in->cls = C_MULL;
    } else if (starts_with(m, "mul") || starts_with(m, "mla") || starts_with(m, "mls") || starts_with(m, "smul")
               || starts_with(m, "smla") || starts_with(m, "smmu") || starts_with(m, "smml")) {
        in->cls = C_MUL;
    } else if (starts_with(m, "sdiv") || starts_with(m, "udiv")) {
        in->cls = C_DIV;
    } else if (is_branch(m)) {
        in->cls = C_BRANCH;
        in->is_call = (uint8_t)(!strcmp(m, "bl") || !strcmp(m, "blx"));
    }
}

static uint32_t cost(const insn_t *in)
{
    switch (in->cls) {
    case C_LOAD: return 2u;
    case C_LDRD: return 3u;
    case C_MULTI: return 1u + in->nregs;
    case C_DIV: return 12u;
    default: return 1u;
    }
}

static void finish(const frame_t *f)
{
    fn_t *fn = &s_fn[f->fn];
    uint64_t d = s_now.insns - f->at_entry.insns;
    int k;
    if (fn->skip == SKIP_WITH_FIRST) {
        if ((f->fn != 0) && (s_fn[0].skipped < s_fn[0].skip)) { fn->skipped++; return; }
    } else if (fn->skipped < fn->skip) {
        fn->skipped++;
        return;
    }
    fn->calls++;
    if (fn->calls == 1 || d < fn->min) { fn->min = d; }
    if (d > fn->max) { fn->max = d; }
    fn->sum.insns += d;
    fn->sum.cycles += s_now.cycles - f->at_entry.cycles;
    fn->sum.taken += s_now.taken - f->at_entry.taken;
    for (k = 0; k < C_COUNT; k++) { fn->sum.n[k] += s_now.n[k] - f->at_entry.n[k]; }
}

static void on_exec(unsigned int vcpu, void *userdata)
{
    const insn_t *in = userdata;
    (void)vcpu;
    if (s_prev != NULL) {
        const int jumped = in->vaddr != s_prev->vaddr + s_prev->size;
        if ((s_prev->cls == C_BRANCH || s_prev->writes_pc) && jumped) {
            s_now.taken++;
            s_now.cycles += 2u;
        }
    }
    while (s_depth > 0 && in->vaddr == s_stack[s_depth - 1].ret) {
        finish(&s_stack[--s_depth]);
    }
    if (in->fn >= 0 && (s_prev == NULL || !s_prev->is_call)) {
        s_fn[in->fn].untracked++;   /* entered by a jump (tail call): no return address known */
    } else if (in->fn >= 0 && s_depth < MAX_DEPTH) {
        frame_t *f = &s_stack[s_depth++];
        f->fn = in->fn;
        f->ret = s_prev->vaddr + s_prev->size;
        f->at_entry = s_now;
    }
    if (s_depth > 0) { ((insn_t *)userdata)->execs++; }
    s_now.insns++;
    s_now.cycles += cost(in);
    s_now.n[in->cls]++;
    s_prev = in;
}

static insn_t *lookup(uint64_t vaddr, uint32_t size, const struct qemu_plugin_insn *qi)
{
    uint32_t h = (uint32_t)((vaddr >> 1) * 2654435761u) & (HASH_SIZE - 1u);
    int i;
    while (s_table[h] != NULL) {
        if (s_table[h]->vaddr == vaddr && s_table[h]->size == size) { return s_table[h]; }
        h = (h + 1u) & (HASH_SIZE - 1u);
    }
    s_table[h] = calloc(1, sizeof(insn_t));
    if (s_table[h] == NULL) { abort(); }
    s_table[h]->vaddr = vaddr;
    s_table[h]->size = size;
    s_table[h]->fn = -1;
    for (i = 0; i < s_nfn; i++) {
        if (s_fn[i].entry == vaddr) { s_table[h]->fn = (int8_t)i; }
    }
    {
        char *d = qemu_plugin_insn_disas(qi);
        classify(s_table[h], d ? d : "");
        free(d);
    }
    return s_table[h];
}

static void on_translate(qemu_plugin_id_t id, struct qemu_plugin_tb *tb)
{
    size_t n = qemu_plugin_tb_n_insns(tb), i;
    (void)id;
    for (i = 0; i < n; i++) {
        struct qemu_plugin_insn *qi = qemu_plugin_tb_get_insn(tb, i);
        insn_t *in = lookup(qemu_plugin_insn_vaddr(qi), (uint32_t)qemu_plugin_insn_size(qi), qi);
        qemu_plugin_register_vcpu_insn_exec_cb(qi, on_exec, QEMU_PLUGIN_CB_NO_REGS, in);
    }
}

static void report(qemu_plugin_id_t id, void *userdata)
{
    char line[2048];
    int i;
    (void)id; (void)userdata;
    for (i = 0; i < s_nfn; i++) {
        const fn_t *f = &s_fn[i];
        const counters_t *c = &f->sum;
        snprintf(line, sizeof line,
                 "icount %s calls=%" PRIu64 " insns=%" PRIu64 " min=%" PRIu64 " max=%" PRIu64
                 " cycles=%" PRIu64 " alu=%" PRIu64 " loads=%" PRIu64 " stores=%" PRIu64 " ldrd=%" PRIu64
                 " multi=%" PRIu64 " mul=%" PRIu64 " mull=%" PRIu64 " div=%" PRIu64 " branches=%" PRIu64
                 " taken=%" PRIu64 " untracked=%" PRIu64 "\n",
                 f->name, f->calls, c->insns, f->min, f->max, c->cycles, c->n[C_ALU], c->n[C_LOAD],
                 c->n[C_STORE], c->n[C_LDRD], c->n[C_MULTI], c->n[C_MUL], c->n[C_MULL], c->n[C_DIV],
                 c->n[C_BRANCH], c->taken, f->untracked);
        qemu_plugin_outs(line);
    }
    if (s_profile != NULL) {
        FILE *f = fopen(s_profile, "w");
        uint32_t h;
        if (f == NULL) { qemu_plugin_outs("wt_icount: cannot write the profile\n"); return; }
        for (h = 0; h < HASH_SIZE; h++) {
            if (s_table[h] != NULL && s_table[h]->execs != 0u) {
                fprintf(f, "%" PRIx64 " %" PRIu64 "\n", s_table[h]->vaddr, s_table[h]->execs);
            }
        }
        fclose(f);
    }
}

WT_QEMU_PLUGIN_EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info, int argc,
                                              char **argv)
{
    int i;
    if (info->target_name == NULL || strcmp(info->target_name, "arm") != 0) {
        fprintf(stderr, "wt_icount: an arm target is needed\n");
        return -1;
    }
    for (i = 0; i < argc; i++) {
        if (starts_with(argv[i], "fn=") && s_nfn < MAX_FN) {
            char *colon;
            fn_t *f = &s_fn[s_nfn];
            f->entry = strtoull(argv[i] + 3, &colon, 0) & ~(uint64_t)1;
            if (*colon != ':') { fprintf(stderr, "wt_icount: fn=ADDR:NAME, not %s\n", argv[i]); return -1; }
            snprintf(f->name, sizeof f->name, "%s", colon + 1);
            f->skip = UINT64_MAX;
            {
                char *skip = strchr(f->name, ':');
                if (skip != NULL) {
                    *skip = '\0';
                    f->skip = (skip[1] == '@') ? SKIP_WITH_FIRST : strtoull(skip + 1, NULL, 0);
                }
            }
            s_nfn++;
        } else if (starts_with(argv[i], "profile=")) {
            s_profile = argv[i] + 8;
        } else if (starts_with(argv[i], "skip=")) {
            s_skip = strtoull(argv[i] + 5, NULL, 0);
        } else {
            fprintf(stderr, "wt_icount: unknown argument %s\n", argv[i]);
            return -1;
        }
    }
    for (i = 0; i < s_nfn; i++) {
        if (s_fn[i].skip == UINT64_MAX) { s_fn[i].skip = s_skip; }
    }
    qemu_plugin_register_vcpu_tb_trans_cb(id, on_translate);
    qemu_plugin_register_atexit_cb(id, report, NULL);
    return 0;
}
