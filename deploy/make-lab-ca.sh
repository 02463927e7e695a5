#!/usr/bin/env bash
# A lab CA and certificates for democap's TLS (docs/security.md), in one
# command with Debian's openssl:
#   deploy/make-lab-ca.sh DIR [HOST_OR_IP...]
# writes into DIR (keys mode 600):
#   ca.pem ca.key           the lab CA (clients trust ca.pem: democap --tls-ca)
#   server.pem server.key   for democap-server --tls-cert/--tls-key; names
#                           localhost, 127.0.0.1, ::1 and every HOST_OR_IP given
#   client.pem client.key   a client certificate (CN democap-client) for
#                           mutual TLS (democap-server --tls-client-ca DIR/ca.pem)
# EC P-256 keys, valid 825 days. Run again into a new DIR to rotate.
set -euo pipefail
if (($# < 1)) || [[ $1 == -h || $1 == --help ]]; then
  sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'
  exit $(($# < 1 ? 2 : 0))
fi
dir=$1
shift
mkdir -p "$dir"
umask 077
san="DNS:localhost,IP:127.0.0.1,IP:::1"
for h in "$@"; do
  if [[ $h =~ ^[0-9.]+$ || $h == *:* ]]; then san+=",IP:$h"; else san+=",DNS:$h"; fi
done
key() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1" 2>/dev/null; }
key "$dir/ca.key"
openssl req -x509 -new -key "$dir/ca.key" -sha256 -days 825 -subj "/CN=democap lab CA" \
  -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" \
  -out "$dir/ca.pem"
sign() {  # sign NAME CN EXTENSIONS
  key "$dir/$1.key"
  openssl req -new -key "$dir/$1.key" -subj "/CN=$2" -out "$dir/$1.csr"
  printf '%s\n' "$3" >"$dir/$1.ext"
  openssl x509 -req -in "$dir/$1.csr" -CA "$dir/ca.pem" -CAkey "$dir/ca.key" -CAcreateserial \
    -days 825 -sha256 -extfile "$dir/$1.ext" -out "$dir/$1.pem" 2>/dev/null
  rm -f "$dir/$1.csr" "$dir/$1.ext"
}
sign server democap-server "subjectAltName=$san
extendedKeyUsage=serverAuth
basicConstraints=CA:FALSE"
sign client democap-client "extendedKeyUsage=clientAuth
basicConstraints=CA:FALSE"
rm -f "$dir/ca.srl"
chmod 644 "$dir/ca.pem" "$dir/server.pem" "$dir/client.pem"
echo "lab CA in $dir: ca.pem, server.pem/key ($san), client.pem/key"
