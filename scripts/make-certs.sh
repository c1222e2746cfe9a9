#!/usr/bin/env bash
# Make a certificate authority and one certificate per teleop host for the
# Zenoh link's mutual TLS (transport.zenoh.ca / cert / key).
#
#   scripts/make-certs.sh DIR NAME [SAN...]
#
# creates DIR/ca.pem + DIR/ca.key (once; reused when present) and
# DIR/NAME.pem + DIR/NAME.key, a certificate signed by that CA for the
# subject alternative names SAN (default: DNS:localhost IP:127.0.0.1), e.g.
#
#   scripts/make-certs.sh certs operator IP:192.0.2.10
#   scripts/make-certs.sh certs robot    IP:192.0.2.20
#
# Copy ca.pem and each host's own NAME.pem/NAME.key to that host; keep
# ca.key off both. These are lab certificates (P-256, valid 30 days): for
# anything beyond a lab use your institution's PKI, and never commit a
# private key. The tests make throw-away ones with this script.
set -euo pipefail
dir=${1:?usage: make-certs.sh DIR NAME [SAN...]}
name=${2:?usage: make-certs.sh DIR NAME [SAN...]}
shift 2
sans=("$@")
[ ${#sans[@]} -gt 0 ] || sans=(DNS:localhost IP:127.0.0.1)
mkdir -p "$dir"
umask 077
if [ ! -f "$dir/ca.pem" ]; then
    openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
        -keyout "$dir/ca.key" -out "$dir/ca.pem" -days 30 \
        -subj "/CN=teleop lab CA" \
        -addext "basicConstraints=critical,CA:TRUE" \
        -addext "keyUsage=critical,keyCertSign,cRLSign" 2>/dev/null
fi
san=$(IFS=,; echo "${sans[*]}")
ext=$(mktemp)
trap 'rm -f "$ext" "$dir/$name.csr"' EXIT
printf 'subjectAltName=%s\nbasicConstraints=critical,CA:FALSE\nkeyUsage=critical,digitalSignature\nextendedKeyUsage=serverAuth,clientAuth\n' "$san" >"$ext"
openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
    -keyout "$dir/$name.key" -out "$dir/$name.csr" -subj "/CN=$name" 2>/dev/null
openssl x509 -req -in "$dir/$name.csr" -CA "$dir/ca.pem" -CAkey "$dir/ca.key" \
    -CAcreateserial -out "$dir/$name.pem" -days 30 -extfile "$ext" 2>/dev/null
echo "$dir/$name.pem $dir/$name.key (CA $dir/ca.pem)"
