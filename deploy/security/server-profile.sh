#!/usr/bin/env bash
# Writes a copy of the Fast DDS profiles file whose atena_discovery_server participant carries the
# DDS-Security properties of identity NAME under PKI_DIR (made by make-pki.sh; the default set has
# "discovery-server", role server: it joins the domain and relays discovery, no user topic).
#
#   deploy/security/server-profile.sh PKI_DIR NAME IN_PROFILES OUT_PROFILES
#   fastdds discovery -i 0 -l IP -p PORT -x atena_discovery_server@OUT_PROFILES
#
# Why a server needs this: with allow_unauthenticated_participants false, secured clients accept
# discovery data only from an authenticated participant, so an unsecured server relays nothing
# and no client ever matches another. The processes take --security instead (common/dds/security.cc).
set -euo pipefail
[ $# -eq 4 ] || { sed -n '2,7p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
pki="$(cd "$1" && pwd)"; name="$2"; in="$3"; out="$4"
for f in ca/cert.pem governance.p7s "$name/cert.pem" "$name/key.pem" "$name/permissions.p7s"; do
  [ -r "$pki/$f" ] || { echo "server-profile.sh: $pki/$f is missing (deploy/security/make-pki.sh $pki server:$name)" >&2; exit 1; }
done
grep -q 'profile_name="atena_discovery_server"' "$in" || { echo "server-profile.sh: $in has no atena_discovery_server profile" >&2; exit 1; }
props="$(cat <<EOF
        <propertiesPolicy><properties>
          <property><name>dds.sec.auth.plugin</name><value>builtin.PKI-DH</value></property>
          <property><name>dds.sec.auth.builtin.PKI-DH.identity_ca</name><value>file://$pki/ca/cert.pem</value></property>
          <property><name>dds.sec.auth.builtin.PKI-DH.identity_certificate</name><value>file://$pki/$name/cert.pem</value></property>
          <property><name>dds.sec.auth.builtin.PKI-DH.private_key</name><value>file://$pki/$name/key.pem</value></property>
          <property><name>dds.sec.access.plugin</name><value>builtin.Access-Permissions</value></property>
          <property><name>dds.sec.access.builtin.Access-Permissions.permissions_ca</name><value>file://$pki/ca/cert.pem</value></property>
          <property><name>dds.sec.access.builtin.Access-Permissions.governance</name><value>file://$pki/governance.p7s</value></property>
          <property><name>dds.sec.access.builtin.Access-Permissions.permissions</name><value>file://$pki/$name/permissions.p7s</value></property>
          <property><name>dds.sec.crypto.plugin</name><value>builtin.AES-GCM-GMAC</value></property>
        </properties></propertiesPolicy>
EOF
)"
# Insert before the </rtps> that closes the server's participant profile.
PROPS="$props" awk '
  /profile_name="atena_discovery_server"/ { inside = 1 }
  inside && /<\/rtps>/ { print ENVIRON["PROPS"]; inside = 0 }
  { print }
' "$in" >"$out"
grep -q 'dds.sec.auth.plugin' "$out" || { echo "server-profile.sh: could not insert the properties into $out" >&2; exit 1; }
