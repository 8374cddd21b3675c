## Reference outputs of catlearn's slpSUSTAIN for ctxmem.sustain.slp_sustain.
##
## Run from this folder with catlearn 1.1 installed (install.packages("catlearn")):
##     Rscript make_fixtures.R
## or, with catlearn's R sources in a folder (slpSUSTAIN.R, nosof94train.R, medin87train.R,
## convertSUSTAIN.R, nosof94sustain.R):
##     CATLEARN_R=/path/to/catlearn/R Rscript make_fixtures.R
##
## Each fixture NAME is written as NAME_meta.csv (colskip, ndims, nunits, r, beta, d, eta, tau,
## maxcat, ties, seed), NAME_dims.csv, NAME_tr.csv (the trial matrix as given to slpSUSTAIN),
## NAME_xtdo.csv (probabilities, winning, activation, recognition_score, endorsement),
## NAME_lambda.csv, NAME_w.csv, NAME_cluster.csv (the final state) and, where the run starts from
## a given state, NAME_init_lambda.csv, NAME_init_cluster.csv, NAME_init_w.csv.

src <- Sys.getenv("CATLEARN_R")
if (nzchar(src)) {
    for (f in c("slpSUSTAIN.R", "nosof94train.R", "medin87train.R", "convertSUSTAIN.R",
                "nosof94sustain.R")) source(file.path(src, f))
} else {
    library(catlearn)
}
options(digits = 17)

wcsv <- function(x, file) {
    write.csv(x, file, row.names = FALSE)
}

fixture <- function(name, st, tr, ties = "first", seed = NA) {
    if (!is.na(seed)) set.seed(seed)
    out <- slpSUSTAIN(st, tr, xtdo = TRUE, ties = ties)
    ndims <- length(st$dims)
    meta <- data.frame(colskip = st$colskip, ndims = ndims, nunits = sum(st$dims),
                       r = st$r, beta = st$beta, d = st$d, eta = st$eta, tau = st$tau,
                       maxcat = if (is.null(st$maxcat)) 0 else st$maxcat,
                       ties = ties, seed = seed)
    wcsv(meta, paste0(name, "_meta.csv"))
    wcsv(matrix(st$dims, nrow = 1), paste0(name, "_dims.csv"))
    wcsv(tr, paste0(name, "_tr.csv"))
    x <- out$xtdo
    np <- ncol(x) - 4
    colnames(x) <- c(paste0("p", seq_len(np)), "winning", "activation",
                     "recognition_score", "endorsement")
    wcsv(x, paste0(name, "_xtdo.csv"))
    wcsv(matrix(out$lambda, nrow = 1), paste0(name, "_lambda.csv"))
    wcsv(out$w, paste0(name, "_w.csv"))
    wcsv(out$cluster, paste0(name, "_cluster.csv"))
    if (length(st$cluster) > 1) {
        wcsv(matrix(st$lambda, nrow = 1), paste0(name, "_init_lambda.csv"))
        wcsv(st$cluster, paste0(name, "_init_cluster.csv"))
        wcsv(st$w, paste0(name, "_init_w.csv"))
    } else if (any(st$lambda != 1)) {
        wcsv(matrix(st$lambda, nrow = 1), paste0(name, "_init_lambda.csv"))
    }
    invisible(out)
}

love <- c(9.01245, 1.252233, 16.924073, 0.092327)
shj_st <- list(r = love[1], beta = love[2], d = love[3], eta = love[4], tau = 0.0,
               lambda = c(1, 1, 1), dims = c(2, 2, 2), cluster = NA, w = NA, colskip = 4)

## G1: the first two subjects of each problem of nosof94sustain (its trial matrices).
first <- NULL
for (cond in 1:6) {
    tr <- nosof94train(cond, blocks = 16, absval = 0, blkstyle = "eights", missing = "pad",
                       subjs = 100, seed = 7624)
    starts <- which(tr[, "ctrl"] == 1)
    first <- rbind(first, tr[starts[1]:(starts[3] - 1), ])
}
fixture("G1_nosof94_first", shj_st, first)

## G2: nosof94sustain in full (600 subjects x 256 trials): its trial matrix and its table.
big <- NULL
for (cond in 1:6) {
    big <- rbind(big, nosof94train(cond, blocks = 16, absval = 0, blkstyle = "eights",
                                   missing = "pad", subjs = 100, seed = 7624))
}
gz <- gzfile("G2_nosof94sustain_tr.csv.gz", "w")
write.csv(big, gz, row.names = FALSE)
close(gz)
wcsv(nosof94sustain(), "G2_nosof94sustain_table.csv")

## G3: three categories (catlearn's output-unit recruitment rule), random orders.
set.seed(11)
stim <- as.matrix(expand.grid(a = 0:1, b = 0:1, c = 0:1))
cat3 <- c(1, 1, 2, 2, 3, 3, 1, 2)
rows <- NULL
for (blk in 1:6) {
    for (s in sample(8)) {
        x <- c(1 - stim[s, 1], stim[s, 1], 1 - stim[s, 2], stim[s, 2], 1 - stim[s, 3], stim[s, 3])
        t <- as.numeric(1:3 == cat3[s])
        rows <- rbind(rows, c(0, blk, s, x, t))
    }
}
rows[1, 1] <- 1
colnames(rows) <- c("ctrl", "blk", "stim", "x1", "x2", "y1", "y2", "z1", "z2", "t1", "t2", "t3")
st3 <- shj_st
st3$colskip <- 3
fixture("G3_three_categories", st3, rows)

## G4: a given initial state (clusters, weights and tunings), a reset half-way, frozen tests.
st4 <- shj_st
st4$lambda <- c(1.5, 0.8, 1.2)
st4$cluster <- rbind(c(1, 0, 0.7, 0.3, 1, 0, 1, 0), c(0, 1, 0.4, 0.6, 0, 1, 0, 1))
st4$w <- rbind(c(0, 0, 0, 0, 0, 0, 0.4, -0.1), c(0, 0, 0, 0, 0, 0, -0.05, 0.3))
tr4 <- nosof94train(3, blocks = 4, absval = 0, blkstyle = "eights", missing = "pad",
                    subjs = 2, seed = 99)
tr4[1, "ctrl"] <- 0
test <- tr4[tr4[, "blk"] == 1, ]
test[, "ctrl"] <- 2
tr4 <- rbind(tr4, test)
fixture("G4_init_state", st4, tr4)

## G5: unsupervised learning with tau and no cap on clusters, then frozen unsupervised tests.
st5 <- list(r = 9.998779, beta = 6.3963, d = 1.977312, eta = 0.096564, tau = 0.5,
            lambda = c(1, 1, 1, 1), dims = c(2, 2, 2, 2), cluster = NA, w = NA,
            colskip = 3, maxcat = 0)
tr5 <- medin87train(blocks = 3, subjs = 2, seed = 5)
tail5 <- tr5[1:10, ]
tail5[, "ctrl"] <- 5
fixture("G5_unsupervised", st5, rbind(tr5, tail5))

## G6: unsupervised with maxcat = 3 and a higher tau (the cap binds).
st6 <- st5
st6$maxcat <- 3
st6$tau <- 0.8
fixture("G6_maxcat", st6, medin87train(blocks = 4, subjs = 2, seed = 21))

## G7: one-unit (continuous) dimensions, halved by eq. 4 as catlearn does, two categories.
set.seed(3)
n <- 60
xy <- matrix(runif(2 * n), ncol = 2)
lab <- ifelse(xy[, 1] + 0.3 * xy[, 2] > 0.65, 2, 1)
tr7 <- cbind(ctrl = c(1, rep(0, n - 1)), xy, t1 = as.numeric(lab == 1), t2 = as.numeric(lab == 2))
colnames(tr7) <- c("ctrl", "x", "y", "t1", "t2")
st7 <- list(r = 2.5, beta = 3, d = 8, eta = 0.15, tau = 0, lambda = c(1, 1), dims = c(1, 1),
            cluster = NA, w = NA, colskip = 1)
fixture("G7_one_unit", st7, tr7)

## G8: ties = "random" after set.seed(2024), on problems whose activations tie exactly.
fixture("G8_ties_random_typeVI", shj_st, first[first[, "cond"] == 6, ], ties = "random",
        seed = 2024)
fixture("G9_ties_random_unsupervised", st5, tr5, ties = "random", seed = 7)

## G10: ties = "random" where they bite: two clusters equidistant from the stimuli, equal
## tunings; frozen unsupervised trials, unsupervised learning, then frozen trials again.
st10 <- st5
st10$tau <- 0
st10$cluster <- rbind(c(1, 0, 1, 0, 1, 0, 1, 0), c(0, 1, 0, 1, 0, 1, 0, 1))
st10$w <- rbind(c(0.2, 0, 0.2, 0, 0.2, 0, 0.2, 0), c(0, 0.2, 0, 0.2, 0, 0.2, 0, 0.2))
balanced <- rbind(c(1, 0, 1, 0, 0, 1, 0, 1), c(0, 1, 0, 1, 1, 0, 1, 0), c(1, 0, 0, 1, 1, 0, 0, 1),
                  c(0, 1, 1, 0, 0, 1, 1, 0), c(1, 0, 0, 1, 0, 1, 1, 0), c(0, 1, 1, 0, 1, 0, 0, 1))
pick <- balanced[rep(1:6, 5), ]
ctrl10 <- c(rep(5, 10), rep(3, 10), rep(5, 10))
tr10 <- cbind(ctrl = ctrl10, blk = 1, stim = 0, pick)
colnames(tr10) <- c("ctrl", "blk", "stim", "w1", "w2", "x1", "x2", "y1", "y2", "z1", "z2")
fixture("G10_ties_random_frozen", st10, tr10, ties = "random", seed = 3)
