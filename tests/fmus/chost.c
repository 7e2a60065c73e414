/* A minimal FMI 2.0 co-simulation host in C, with no Python in the process: the tests run the
 * FMUs in it to check that they load and run in a non-Python host without LD_PRELOAD.
 *
 * chost SCRIPT reads lines of
 *   fmu NAME DIR MODEL_IDENTIFIER GUID      (DIR: the extracted FMU)
 *   real|integer|boolean|string NAME VR VALUE   (set before initialization)
 *   connect FROM VR TO VR                   (Real output -> Real input, before TO steps)
 *   output NAME VR                          (a Real printed after every step)
 *   run STEP STOP
 * and steps the FMUs in the order declared (Gauss-Seidel), printing one CSV line per step.
 * Any status other than fmi2OK/fmi2Warning ends it with exit code 2 and the status on stderr.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#define MAX 16

typedef struct {
    char name[64];
    void *lib;
    fmi2Component c;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2SetBooleanTYPE *set_boolean;
    fmi2SetStringTYPE *set_string;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
} Fmu;

typedef struct { int from, to; fmi2ValueReference from_vr, to_vr; } Connection;

static Fmu fmus[MAX];
static int nfmus = 0;
static Connection connections[4 * MAX];
static int nconnections = 0;
static struct { int fmu; fmi2ValueReference vr; } outputs[4 * MAX];
static int noutputs = 0;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s %d %s] ", name, status, category);
    vfprintf(stderr, message, args);
    fputc('\n', stderr);
    va_end(args);
}

static void check(fmi2Status status, const char *call, const char *fmu) {
    if (status <= fmi2Warning) return;
    fprintf(stderr, "%s of %s returned status %d\n", call, fmu, status);
    exit(2);
}

static void *symbol(Fmu *f, const char *name) {
    void *p = dlsym(f->lib, name);
    if (p == NULL) {
        fprintf(stderr, "%s: %s missing\n", f->name, name);
        exit(2);
    }
    return p;
}

static int find(const char *name) {
    for (int i = 0; i < nfmus; i++)
        if (strcmp(fmus[i].name, name) == 0) return i;
    fprintf(stderr, "unknown FMU %s\n", name);
    exit(2);
}

/* file:// URI of a folder, percent-encoding every byte outside [A-Za-z0-9/._-]. */
static void to_uri(const char *path, char *uri, size_t size) {
    size_t n = (size_t)snprintf(uri, size, "file://");
    for (const unsigned char *p = (const unsigned char *)path; *p && n + 4 < size; p++) {
        if ((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9') ||
            strchr("/._-", *p))
            uri[n++] = (char)*p;
        else
            n += (size_t)snprintf(uri + n, size - n, "%%%02X", *p);
    }
    uri[n] = '\0';
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static void open_fmu(const char *name, const char *dir, const char *id, const char *guid) {
    Fmu *f = &fmus[nfmus++];
    snprintf(f->name, sizeof f->name, "%s", name);
    char path[4096], resources[4096], uri[8192];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (f->lib == NULL) {
        fprintf(stderr, "cannot load %s: %s\n", path, dlerror());
        exit(2);
    }
    f->instantiate = symbol(f, "fmi2Instantiate");
    f->setup = symbol(f, "fmi2SetupExperiment");
    f->enter = symbol(f, "fmi2EnterInitializationMode");
    f->exit_init = symbol(f, "fmi2ExitInitializationMode");
    f->set_real = symbol(f, "fmi2SetReal");
    f->set_integer = symbol(f, "fmi2SetInteger");
    f->set_boolean = symbol(f, "fmi2SetBoolean");
    f->set_string = symbol(f, "fmi2SetString");
    f->get_real = symbol(f, "fmi2GetReal");
    f->do_step = symbol(f, "fmi2DoStep");
    f->terminate = symbol(f, "fmi2Terminate");
    f->free_instance = symbol(f, "fmi2FreeInstance");
    snprintf(resources, sizeof resources, "%s/resources", dir);
    to_uri(resources, uri, sizeof uri);
    f->c = f->instantiate(name, fmi2CoSimulation, guid, uri, &callbacks, fmi2False, fmi2False);
    if (f->c == NULL) {
        fprintf(stderr, "fmi2Instantiate of %s failed\n", name);
        exit(2);
    }
    check(f->setup(f->c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment", name);
    check(f->enter(f->c), "fmi2EnterInitializationMode", name);
}

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: chost SCRIPT\n");
        return 2;
    }
    FILE *script = fopen(argv[1], "r");
    if (script == NULL) {
        perror(argv[1]);
        return 2;
    }
    char line[8192];
    double step = 0, stop = 0;
    while (fgets(line, sizeof line, script)) {
        line[strcspn(line, "\n")] = '\0';
        char kind[16], a[4096], b[4096], c[256], d[256];
        unsigned vr, vr2;
        if (sscanf(line, "%15s", kind) != 1) continue;
        if (strcmp(kind, "fmu") == 0 && sscanf(line, "fmu %63s %4095s %255s %255s", a, b, c, d) == 4) {
            open_fmu(a, b, c, d);
        } else if (strcmp(kind, "connect") == 0 && sscanf(line, "connect %63s %u %63s %u", a, &vr, b, &vr2) == 4) {
            connections[nconnections++] = (Connection){find(a), find(b), vr, vr2};
        } else if (strcmp(kind, "output") == 0 && sscanf(line, "output %63s %u", a, &vr) == 2) {
            outputs[noutputs].fmu = find(a);
            outputs[noutputs++].vr = vr;
        } else if (strcmp(kind, "run") == 0 && sscanf(line, "run %lf %lf", &step, &stop) == 2) {
            break;
        } else if (sscanf(line, "%15s %63s %u %n", kind, a, &vr, (int[]){0}) == 3) {
            Fmu *f = &fmus[find(a)];
            const char *value = strchr(strchr(strchr(line, ' ') + 1, ' ') + 1, ' ');
            value = value ? value + 1 : "";
            fmi2ValueReference ref = vr;
            if (strcmp(kind, "real") == 0) {
                fmi2Real v = strtod(value, NULL);
                check(f->set_real(f->c, &ref, 1, &v), "fmi2SetReal", f->name);
            } else if (strcmp(kind, "integer") == 0) {
                fmi2Integer v = atoi(value);
                check(f->set_integer(f->c, &ref, 1, &v), "fmi2SetInteger", f->name);
            } else if (strcmp(kind, "boolean") == 0) {
                fmi2Boolean v = atoi(value) != 0;
                check(f->set_boolean(f->c, &ref, 1, &v), "fmi2SetBoolean", f->name);
            } else if (strcmp(kind, "string") == 0) {
                fmi2String v = value;
                check(f->set_string(f->c, &ref, 1, &v), "fmi2SetString", f->name);
            }
        } else {
            fprintf(stderr, "cannot read: %s\n", line);
            return 2;
        }
    }
    fclose(script);
    for (int i = 0; i < nfmus; i++) check(fmus[i].exit_init(fmus[i].c), "fmi2ExitInitializationMode", fmus[i].name);
    long steps = (long)(stop / step + 0.5);
    for (long n = 0; n < steps; n++) {
        double t = n * step;
        for (int i = 0; i < nfmus; i++) {
            for (int k = 0; k < nconnections; k++) {
                if (connections[k].to != i) continue;
                Fmu *from = &fmus[connections[k].from];
                fmi2Real v;
                check(from->get_real(from->c, &connections[k].from_vr, 1, &v), "fmi2GetReal", from->name);
                check(fmus[i].set_real(fmus[i].c, &connections[k].to_vr, 1, &v), "fmi2SetReal", fmus[i].name);
            }
            check(fmus[i].do_step(fmus[i].c, t, step, fmi2True), "fmi2DoStep", fmus[i].name);
        }
        printf("%.17g", t + step);
        for (int k = 0; k < noutputs; k++) {
            Fmu *f = &fmus[outputs[k].fmu];
            fmi2Real v;
            check(f->get_real(f->c, &outputs[k].vr, 1, &v), "fmi2GetReal", f->name);
            printf(",%.17g", v);
        }
        printf("\n");
    }
    for (int i = 0; i < nfmus; i++) {
        check(fmus[i].terminate(fmus[i].c), "fmi2Terminate", fmus[i].name);
        fmus[i].free_instance(fmus[i].c);
    }
    return 0;
}
